"""Live view of the drill-string rig emulator: its topics over the Foxglove WebSocket protocol."""
