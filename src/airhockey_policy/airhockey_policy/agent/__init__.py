"""The agent interface shared by training, evaluation and the policy node: observation, action
pipeline, rewards, DreamerV3 policy wrapper and the policy registry."""
