# rl-zoo3 config: TD3 residual policy over the ILC feedforward schedule on the
# catenary–pantograph env: the shipped `pretrained` controller is `--seed 1` of this config.
# The schedule (ILC tables at `residual.speeds_kmh`, fitted on seeds 1000..1014
# before training) gives the span-periodic command; the policy adds a correction
# of at most `scale` x max_force_N and sees the feedforward command as an extra
# observation element.
# Hyperparameters: assumption, SB3's TD3 defaults for continuous control, with a
# short horizon (gamma 0.95: ~20 control steps = 0.1 s, longer than lag + delay).
# Format: an rl-zoo3 hyperparameter file (python -m rl_zoo3.train --algo ALGO --env ENV_ID
# --gym-packages cpvt_env --conf-file THIS) with cpvt's additions under `cpvt:` (train/config.py).
description: TD3 residual policy over the ILC feedforward schedule (the shipped pretrained controller, seed 1)
cpvt_env/ActivePantograph-v0:
  n_timesteps: 80000
  policy: MlpPolicy
  n_envs: 1
  normalize: {norm_obs: true, norm_reward: false}  # observations only
  env_kwargs:
    speed_kmh: [195.0, 330.0]  # km/h, drawn per episode (evaluation: 200-325)
    final_metrics: false  # training episodes skip the passive run-out
    preview_m: [2.0, 4.0, 6.0]  # m ahead: static elasticity preview (the line is known)
    section_progress: true  # share of the controlled section done (the horizon is known)
  monitor_kwargs: {info_keywords: [episode_force_std_N]}
  learning_rate: 0.0003
  buffer_size: 100000
  batch_size: 256
  gamma: 0.95
  train_freq: 1
  gradient_steps: 1
  learning_starts: 2000
  noise_type: normal  # exploration noise on the residual action (rl-zoo3 style)
  noise_std: 0.1
  policy_kwargs: {net_arch: [128, 128]}
cpvt:  # cpvt train's additions (rl-zoo3 ignores this section)
  algo: td3
  vec_env: dummy
  eval_freq: 10000  # env steps between evaluations
  eval_episodes: 2
  checkpoint_freq: 10000  # checkpoints to choose from on validation seeds
  residual:  # rl-zoo3 trains this config without the schedule
    speeds_kmh: [190.0, 200.0, 210.0, 220.0, 230.0, 240.0, 250.0, 260.0, 270.0, 280.0, 290.0, 300.0, 310.0, 320.0, 330.0, 340.0]
    scale: 0.3  # residual at most 30 N with the default ±100 N actuator (assumption)
    fit_seed: 1000
    fit_iterations: 15
