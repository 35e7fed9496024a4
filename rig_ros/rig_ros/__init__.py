"""ROS 2 glue shared by the rig's nodes: the topic contract, parameters, the receive
loop, and the run monitor that computes metrics from what goes over the topics."""
