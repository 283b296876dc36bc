# Measured puck state. header.stamp: time of the measurement; header.frame_id: frame of the values
# ("world" or an arm's base frame, e.g. "left/base").
std_msgs/Header header
geometry_msgs/Point position    # m (z is the table surface height in that frame)
float64 yaw                     # rad, in [-pi, pi]
geometry_msgs/Vector3 velocity  # m/s (z unused, 0)
float64 yaw_rate                # rad/s
bool tracked                    # false while tracking is lost: values are the last reading held
