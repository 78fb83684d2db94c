# Measured state of the suspended object's centre of mass (from the object/position tracker).
std_msgs/Header header                # stamp: measurement time; frame_id: "world"
geometry_msgs/Point position          # world frame, m
geometry_msgs/Vector3 velocity        # world frame, m/s (tracker estimate)
bool valid                            # false when the tracker has lost the object
geometry_msgs/Quaternion orientation  # body to world (w, x, y, z); identity = upright as at rest
