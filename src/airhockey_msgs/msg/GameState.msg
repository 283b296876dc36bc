# State of the match. header.stamp: simulation time of the step that produced it.
int8 SIDE_NONE=0
int8 SIDE_LEFT=-1
int8 SIDE_RIGHT=1

uint8 RESET_NONE=0
uint8 RESET_MATCH_START=1
uint8 RESET_GOAL_LEFT=2       # left arm scored
uint8 RESET_GOAL_RIGHT=3      # right arm scored
uint8 RESET_FOUL_LEFT=4       # left arm fouled (puck held on its half too long)
uint8 RESET_FOUL_RIGHT=5
uint8 RESET_STUCK=6           # puck stuck near the centre line
uint8 RESET_OUT_OF_BOUNDS=7
uint8 RESET_REQUESTED=8       # reset service

std_msgs/Header header
uint64 step                   # control steps (20 ms) since the match started
int32 score_left
int32 score_right
int32 faults_left
int32 faults_right
float64 fault_timer           # s the puck has stayed on one half since it last crossed x = 0
int8 fault_side               # half the puck is on, one of SIDE_*
float64 penalty_points_left
float64 penalty_points_right
bool match_over
uint8 last_reset_reason       # one of RESET_*
