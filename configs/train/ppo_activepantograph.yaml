# rl-zoo3 training config for PPO on the catenary–pantograph env.
# Hyperparameters: assumption, common SB3 defaults for continuous control with a
# short horizon (gamma 0.98: ~50 control steps = 0.25 s, a few dropper passings).
# Format: an rl-zoo3 hyperparameter file (python -m rl_zoo3.train --algo ALGO --env ENV_ID
# --gym-packages cpvt_env --conf-file THIS) with cpvt's additions under `cpvt:` (train/config.py).
description: PPO on the CP env, 250-325 km/h, observation preview; plain policy
cpvt_env/ActivePantograph-v0:
  n_timesteps: 200000
  policy: MlpPolicy
  n_envs: 2
  normalize: {norm_obs: true, norm_reward: false}  # observations only
  env_kwargs:
    speed_kmh: [250.0, 325.0]  # km/h, drawn per episode
    final_metrics: false  # training episodes skip the passive run-out
    preview_m: [2.0, 4.0, 6.0]  # m ahead: static elasticity preview (the line is known)
  monitor_kwargs: {info_keywords: [episode_force_std_N]}
  learning_rate: 0.0003
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  policy_kwargs: {net_arch: [128, 128]}
cpvt:  # cpvt train's additions (rl-zoo3 ignores this section)
  algo: ppo
  vec_env: subproc
  eval_freq: 10000  # env steps between evaluations
  eval_episodes: 2
  checkpoint_freq: 20000
