"""DreamerV3 (2024 recipe) in PyTorch: world model, actor-critic, replay, learner and inference.

Plain Python, no rclpy: the policy node and the offline training share these modules.
"""
