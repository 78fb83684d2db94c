# Desired state of the object's centre of mass at one control instant (local planner -> coordinator).
uint8 MODE_TRACK=0             # following the global path with its time law
uint8 MODE_AVOID=1             # IDWA avoiding a predicted collision with a moving obstacle
uint8 MODE_REJOIN=2            # IDWA steering back onto the global path
uint8 MODE_HOLD=3              # hold position (end of motion, cancel or fault)

std_msgs/Header header                 # stamp: when the setpoint is valid; frame_id: "world"
geometry_msgs/Point position           # world frame, m
geometry_msgs/Vector3 velocity         # world frame, m/s
geometry_msgs/Vector3 acceleration     # world frame, m/s^2 (enters the tension equilibrium m(a - g))
float64 time_from_start_s              # s since the motion started
uint8 mode                             # one of MODE_*
