config: td3_residual_line_ad
description: TD3 residual over the line-indexed ILC schedule learning on-line (as
  at run time), on randomised realistic lines (actuator and position error randomised),
  two line envs batched, quasi-static force target
algo: td3
env_id: cpvt_env/ActivePantographLine-v0
env_kwargs:
  line: realistic
  line_length_m: 2000.0
  episode_m: 1000.0
  run_in_m: 200.0
  speed_kmh:
  - 195.0
  - 330.0
  final_metrics: false
  target_force_N: quasi_static
  preview_m:
  - 2.0
  - 4.0
  - 6.0
  section_progress: true
  span_length: true
  position_error_m: 0.1
  odometry_error_pct: 0.1
  balise_spacing_m: 500.0
  actuator_ranges:
    lag_s:
    - 0.005
    - 0.02
    delay_s:
    - 0.0
    - 0.01
    sensor_noise_N:
    - 1.0
    - 5.0
n_envs: 2
vec_env: batched
normalize_obs: true
n_timesteps: 120000
policy: MlpPolicy
hyperparams:
  learning_rate: 0.0003
  buffer_size: 100000
  batch_size: 256
  gamma: 0.95
  train_freq: 1
  gradient_steps: 2
  learning_starts: 2000
  noise_type: normal
  noise_std: 0.1
policy_kwargs:
  net_arch:
  - 128
  - 128
eval_freq: 10000
eval_episodes: 2
checkpoint_freq: 10000
save_replay_buffer: false
residual:
  speeds_kmh:
  - 190.0
  - 200.0
  - 210.0
  - 220.0
  - 230.0
  - 240.0
  - 250.0
  - 260.0
  - 270.0
  - 280.0
  - 290.0
  - 300.0
  - 310.0
  - 320.0
  - 330.0
  - 340.0
  scale: 0.3
  fit_seed: 1000
  fit_iterations: 15
  online_gain: 0.1
seed: 1
resumed_from: null
