# Safety status of one arm's command path (IK node guard or sim bridge input check).
# header.stamp: stamp of the observation the checked command came from.
uint8 OK=0
uint8 NONFINITE_INPUT=1
uint8 JOINT_POSITION=2
uint8 JOINT_VELOCITY=3
uint8 END_EFFECTOR_BOX=4
uint8 ELBOW_HEIGHT=5
uint8 WRIST_HEIGHT=6
uint8 STALE_TARGET=7
uint8 MALFORMED_COMMAND=8
uint8 NO_JOINT_STATE=9

std_msgs/Header header
uint8 status         # one of the constants above
string joint         # offending joint name, empty if not joint-specific
float64 value        # offending value (SI units: rad, rad/s or m)
float64 bound        # the bound it broke (same unit)
bool latched         # true while the fault is latched (cleared by the reset service)
string message       # human-readable reason
