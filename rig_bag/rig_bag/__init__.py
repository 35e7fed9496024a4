"""Record, replay and inspect rosbag2-compatible MCAP bags of the rig (or of any
ROS 2 topics). The bag format itself lives in rig_core.bag (no ROS needed)."""
