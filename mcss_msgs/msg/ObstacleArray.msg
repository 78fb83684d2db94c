# Obstacles reported by the obstacle tracker (or the static set from the scenario).
std_msgs/Header header         # stamp: publication time; frame_id: "world"
Obstacle[] obstacles
