"""ROS-free core of the drill-string rig emulator.

One implementation of each equation, imported by the offline simulator (rigctl),
the ROS 2 nodes and the DAQ bridge:

- plant:      two-disk torsional model with event-located stick/slip (Eq. 1-5)
- tob:        torque on bit (Eq. 3, 5)
- controller: digital sliding-mode controller (Eq. 6-11)
- control:    the controller per sample: predictive mode, bit-speed source (beyond the paper)
- observer:   bit-speed observer from the top encoder and the motor torque (beyond the paper)
- actuator:   frequency-converter emulator (delay, floor, ceiling)
- sensors:    encoder counts, velocity from counts, load-cell noise, scaling
- params:     typed parameters from YAML, validated
- scenarios, simulate, metrics, reproduce, comparison, sweep, plots, cli
"""
