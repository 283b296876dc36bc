# Cartesian mallet target from a policy. header.stamp: stamp of the observation it was computed
# from; header.frame_id: frame of `position` (an arm's base frame, e.g. "left/base").
uint8 STRATEGY_BALANCED=0
uint8 STRATEGY_AGGRESSIVE=1
uint8 STRATEGY_DEFENSIVE=2
uint8 STRATEGY_BASELINE=3
uint8 STRATEGY_HOLD=4

std_msgs/Header header
geometry_msgs/Point position  # m; z is ignored by the IK (held at the mallet height)
uint8 strategy                # active strategy, one of STRATEGY_*
