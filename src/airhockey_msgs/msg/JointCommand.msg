# One joint command for one arm: the desired state [q, qdot] at the END of the current 20 ms
# control cycle. The receiver interpolates over the cycle.
# header.stamp: stamp of the observation (JointState) the command was computed from, so latency
# can be measured end to end. header.frame_id: unused.
std_msgs/Header header
string[] name          # joint names; matched by name, never by index
float64[] position     # rad
float64[] velocity     # rad/s
