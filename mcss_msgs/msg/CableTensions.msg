# Cable tensions, one entry per robot k (index k-1 is robot_<k>), newtons.
std_msgs/Header header         # stamp: measurement (or computation) time
float64[] tensions_n           # N, tension of cable k; NaN when that sensor has no fresh reading
bool[] valid                   # per cable: a fresh, in-range reading (or a feasible expected value)
float64 min_n                  # N, lower tension limit Tmin of the rig (cables must stay taut)
float64 max_n                  # N, upper tension limit Tmax of the rig
