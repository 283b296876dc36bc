# Default parameters of the sim bridge node (airhockey_sim_bridge/config.py is the source of truth;
# tests/test_bridge_config.py checks that this file matches it). All parameters are read-only.
/**:
  ros__parameters:
    seed: 0
    # realtime: one 20 ms step every 20 ms / real_time_factor of wall time (monotonic clock);
    # after a stall of more than max_lag s the schedule re-syncs instead of bursting.
    # lockstep: a step runs once every controlled arm's command stamped with the current
    # observation's stamp has arrived; an arm silent for lockstep_timeout s of wall time counts as
    # late (holds: previous position, zero velocity). Before every controlled arm's first command
    # the bridge waits (re-offering the current observation every 0.5 s).
    mode: realtime
    real_time_factor: 1.0
    max_lag: 0.1
    lockstep_timeout: 1.0
    controlled_arms: [left, right]
    match_steps: 45000
    interpolation: linear          # linear (order -1) | cubic (order 3) | q_linear (order 1)
    start_paused: false
    exit_on_match_end: false
    record_mcap: ""                # e.g. /tmp/match.mcap ('' = no recording)
    report_path: ""                # e.g. /tmp/match_report.json ('' = log only)
    # Observation noise per arm (all off by default; docs/rules_and_penalties.md#stochasticity).
    # The paper's learner noise: puck_position_std 0.002, puck_yaw_std 0.002,
    # opponent_mallet_std 0.01, tracking_loss_hazard 5.0e-6.
    noise:
      left:
        puck_position_std: 0.0
        puck_yaw_std: 0.0
        opponent_mallet_std: 0.0
        tracking_loss_hazard: 0.0
        tracking_loss_steps: [2, 4]
        latency_steps: [0, 0]
      right:
        puck_position_std: 0.0
        puck_yaw_std: 0.0
        opponent_mallet_std: 0.0
        tracking_loss_hazard: 0.0
        tracking_loss_steps: [2, 4]
        latency_steps: [0, 0]
    # Table-wide puck disturbances (off by default).
    disturbance:
      impulse_probability: 0.0
      impulse_std: 0.0
      damping_scale: [1.0, 1.0]
      rim_damping_scale: [1.0, 1.0]
