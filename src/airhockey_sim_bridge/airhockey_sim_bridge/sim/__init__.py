"""MuJoCo tournament simulation core: plain Python, no rclpy (the ROS bridge node wraps it)."""
