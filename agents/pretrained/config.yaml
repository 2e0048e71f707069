config: td3_residual_activepantograph
algo: td3
env_id: cpvt_env/ActivePantograph-v0
env_kwargs:
  speed_kmh:
  - 195.0
  - 330.0
  final_metrics: false
  preview_m:
  - 2.0
  - 4.0
  - 6.0
  section_progress: true
n_envs: 1
vec_env: dummy
normalize_obs: true
n_timesteps: 80000
policy: MlpPolicy
hyperparams:
  learning_rate: 0.0003
  buffer_size: 100000
  batch_size: 256
  gamma: 0.95
  train_freq: 1
  gradient_steps: 1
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
seed: 1
resumed_from: null
