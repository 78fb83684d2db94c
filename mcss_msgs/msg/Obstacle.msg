# One obstacle (spec §3.1, Table 1). All positions in the world frame {O_E} (frame_id "world", z up), metres.
uint8 SHAPE_SPHERE=0
uint8 SHAPE_CYLINDER=1         # vertical axis
uint8 SHAPE_CUBOID=2           # axis-aligned with the world frame

string id                      # stable identifier, e.g. "S1" (the tracker keeps it across messages)
uint8 shape                    # one of SHAPE_*
float64[3] dimensions          # m. sphere: [radius, 0, 0]; cylinder: [radius, height, 0]; cuboid: [size_x, size_y, size_z]
geometry_msgs/Pose pose        # world frame, m. position = the shape's reference point: centre (sphere, cuboid)
                               # or bottom centre (cylinder); orientation: identity (shapes are axis-aligned)
geometry_msgs/Vector3 velocity # world frame, m/s, velocity of the reference point (tracker estimate; zero if static)
bool is_static                 # true for the scenario's known static obstacles
builtin_interfaces/Time stamp  # time of the observation this entry comes from
