task: hit
task_rules:
  max_steps: 250
  behind_share: 0.5
strategy: aggressive
preset: cpu
seed: 0
device: cpu
total_steps: 8000000
workers: 1
backend: mp
torch_threads: 1
prefill_steps: 5000
demo_steps: 0
expert_labels: false
demo_action: target
demo_planner:
  line_up_tolerance: 0.15
  line_up_speed: 0.5
demo_push: 0.0
demo_push_rule: {}
reward_shaping: 0.0
curriculum_starts: 0.0
fixed_opponent: hold
match_steps: 45000
ik_mode: posture
max_episode_steps: 3000
dreamer_size: size1m
dreamer:
  train_ratio: 16.0
  batch_size: 8
  batch_length: 32
  imag_horizon: 15
  imag_last: 16
  lr: 4.0e-05
  warmup: 200
  bc_scale: 0.0
  replay_capacity: 1000000
  replay_mem_gb: 2.0
  compile: true
  actent: 0.0001
noise:
  enabled: true
  own_mallet_std: 0.0005
  action_std: 0.0005
  sim:
    puck_position_std: 0.002
    puck_yaw_std: 0.002
    opponent_mallet_std: 0.01
    tracking_loss_hazard: 5.0e-06
    tracking_loss_steps:
    - 2
    - 4
    latency_steps:
    - 0
    - 0
selfplay:
  enabled: false
  pinned: baseline
  capacity: 25
  snapshot_every_episodes: 200
  prefill: []
  prefill_strategies: []
chunk_steps: 64
save_replay: true
checkpoint_every_s: 600.0
sync_every_updates: 25
history_every_episodes: 200
log_every_steps: 1000
score_window: 100
