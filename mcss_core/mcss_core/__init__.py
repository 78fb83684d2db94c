"""Pure-Python physical model of the MCSS: rig and scenario config, geometry and collision, arm kinematics, cable statics, stability, trajectories (no ROS imports)."""
