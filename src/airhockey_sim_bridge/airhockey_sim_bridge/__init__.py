"""MuJoCo air hockey tournament simulation core and the ROS 2 sim bridge node."""
