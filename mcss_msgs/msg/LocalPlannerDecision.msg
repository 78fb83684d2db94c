# What the local planner (IDWA) did: one message per control step while a motion runs, and one per event
# (a motion started, finished, or a path refused). Replaces the JSON debug string: consumers (the mission,
# benchmarks, an operator) read these typed fields.
uint8 EVENT_STEP=0             # one control step of a running motion
uint8 EVENT_STARTED=1          # a global path was accepted and its motion started
uint8 EVENT_FINISHED=2         # the motion ended; reason says how
uint8 EVENT_PATH_REFUSED=3     # a global path was not run; reason says why

std_msgs/Header header         # stamp: when the decision was made
uint8 event                    # one of EVENT_*
string reason                  # FINISHED: "reached" | "timeout" | "stuck" | "held"; PATH_REFUSED: why; else ""
float64 t_s                    # s since the motion started (the reference's time)
geometry_msgs/Point position   # the reference position after this step (FINISHED: the final one), world, m
uint8 mode                     # ObjectSetpoint MODE_* of the setpoint this step published
# EVENT_STEP: the IDWA decision
uint32 n_tracked               # moving obstacles considered (within the sensing radius)
bool collision_predicted       # the global path's next stretch meets a predicted obstacle
uint32 n_candidates            # velocity candidates scored
uint32 n_admissible            # of them, admissible (no predicted collision, inside the window)
bool feasible                  # an admissible candidate was chosen
float64 score                  # its total score (NaN when none)
string target_source           # where the local target came from (spec §6.4)
string[] critic_names          # the critics of the chosen candidate ...
float64[] critic_scores        # ... and their weighted scores, same order
builtin_interfaces/Time obstacles_stamp  # stamp of the obstacle message this step used (zero: none yet)
float64 step_ms                # wall time of this step in the node, ms
float64 period_ms              # wall time since the previous step, ms (NaN for the first)
# EVENT_STARTED / EVENT_FINISHED
float64 path_length_m          # STARTED: length of the accepted global path, m
uint32 avoid_cycles            # FINISHED: IDWA avoidance cycles in the motion
uint32 escapes                 # FINISHED: escapes from a local minimum
