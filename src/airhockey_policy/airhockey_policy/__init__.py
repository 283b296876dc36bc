"""DreamerV3 agents, the multi-strategy ensemble, the scripted baseline and the policy node."""
