# Numeric error codes of the MCSS actions and services (nav2 style: a number and a name).
# The same numbers live in mcss_core/errors.py (ErrorCode); a test keeps the two in step.
# Results carry `uint16 error_code` (one of these) and `string error_msg` (human-readable detail).
uint16 NONE=0
uint16 UNKNOWN=1
uint16 INVALID_GOAL=2          # NaN/inf coordinates or a malformed request
uint16 OUTSIDE_WORKSPACE=3     # start or goal outside the scenario's workspace box
uint16 START_OCCUPIED=4        # the object at the start collides with an obstacle
uint16 GOAL_OCCUPIED=5         # the object at the goal collides with an obstacle
uint16 NO_VALID_PATH=6         # the planner found no collision-free path
uint16 TENSION_INFEASIBLE=7    # no robot-end placement keeps every tension in [Tmin, Tmax]
uint16 UNREACHABLE=8           # a required robot-end position is outside an arm's reach or joint limits
uint16 UNKNOWN_PLANNER=9       # planner_id not one of the registered planners
uint16 BUSY=10                 # another goal is running
uint16 TIMEOUT=11
uint16 COLLISION=12            # a collision happened during execution
uint16 HARDWARE_FAULT=13       # the supervisor reported a fault (sensor, motion card, tracker)
uint16 CANCELED=14

uint16 code                    # one of the constants above
string name                    # the constant's name, e.g. "GOAL_OCCUPIED"
