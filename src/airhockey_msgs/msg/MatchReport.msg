# End-of-match result. header.stamp: simulation time at the end of the match.
int8 WINNER_DRAW=0
int8 WINNER_LEFT=-1
int8 WINNER_RIGHT=1

std_msgs/Header header
int8 winner                   # one of WINNER_*
int32 score_left
int32 score_right
float64 penalty_points_left
float64 penalty_points_right
uint64 steps
string report_json            # full per-arm report (goals, faults, violations, compute time)
