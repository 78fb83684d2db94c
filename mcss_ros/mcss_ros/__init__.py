"""ROS glue shared by every MCSS node: the node framework (mcss_ros.node) and the message conversions (mcss_ros.conversions)."""
