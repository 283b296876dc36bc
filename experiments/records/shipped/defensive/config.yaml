strategy: defensive
preset: cpu
seed: 2
device: cpu
total_steps: 400000
workers: 1
backend: mp
torch_threads: 1
prefill_steps: 5000
demo_steps: 20000
expert_labels: true
demo_action: target
demo_planner:
  line_up_tolerance: 0.08
  line_up_speed: 0.5
reward_shaping: 0.5
fixed_opponent: ''
match_steps: 45000
max_episode_steps: 3000
dreamer_size: size1m
dreamer:
  train_ratio: 16.0
  batch_size: 8
  batch_length: 32
  imag_horizon: 15
  imag_last: 8
  lr: 0.0001
  warmup: 200
  bc_scale: 1.0
  replay_capacity: 1000000
  replay_mem_gb: 2.0
noise:
  enabled: true
  own_mallet_std: 0.0005
  opponent_mallet_std: 0.01
  puck_std: 0.002
  puck_yaw_std: 0.002
  action_std: 0.0005
  tracking_hazard_rate: 5.0e-06
  tracking_hold_steps:
  - 2
  - 4
selfplay:
  enabled: true
  capacity: 25
  snapshot_every_episodes: 200
  prefill: []
  prefill_strategies: []
chunk_steps: 64
save_replay: true
checkpoint_every_s: 600.0
sync_every_updates: 25
history_every_episodes: 50
log_every_steps: 1000
score_window: 100
