# rl-zoo3 config: td3_residual_line_mix_ws.yaml (TD3 residual over the line-indexed ILC
# schedules, line mix with the wave-speed input and the run-in displacement reference) with
# 3 of 4 episodes on `realistic` instead of 2 of 3, and 180 000 steps instead of 150 000, so
# that the realistic lines get about 135 000 steps (pretrained-line-v2, shipped before, had 120 000,
# the 2 : 1 mix about 100 000) and the EN 50318 lines about 45 000 (2 : 1 mix: about 50 000).
# assumption: the 2 : 1 mix met `ideal` and shifted the realistic mean by -5.9 N at 300 km/h;
# this share and length test whether more realistic steps keep both (docs/control.md).
# Seed 1 of this config is `pretrained-line-v3` (agents/pretrained_line_v3/README.md), the EN 50318
# expert of the shipped `pretrained-line`: `ideal` 60.8 % at 300 km/h, `realistic` 44.8 % at
# 300 km/h, 46.2 % over 250-325 km/h.
# Otherwise every value and its source as in td3_residual_line_mix_ws.yaml.
description: TD3 residual over the line-indexed ILC schedules on a 3 to 1 mix of randomised realistic lines and EN 50318 lines (actuator and position error randomised), two line envs batched, quasi-static force target, displacements from the run-in, wave-speed ratio
cpvt_env/ActivePantographLine-v0:
  n_timesteps: 180000
  policy: MlpPolicy
  n_envs: 2                      # sub-envs of the native vector env, stepped in one batched call (this box: 2 cores)
  normalize: {norm_obs: true, norm_reward: false}  # observations only
  env_kwargs:
    line: [realistic, ideal]     # -; a line mix, one config per episode; training lines: the env's line_seeds 0..999999 (test lines 1000000.. are refused)
    line_weights: [3, 1]         # -; relative draw weights (assumption: see the header, 3 of 4 on the realistic line)
    line_length_m: 2000.0        # m; shorter lines generate faster, room for run-in + episode + run-out
    episode_m: 1000.0            # m; kilometre episodes, as the realistic suite
    run_in_m: 200.0              # m
    speed_kmh: [195.0, 330.0]    # km/h, drawn per episode (the issue: 200-330)
    final_metrics: false         # training episodes skip the passive run-out
    target_force_N: quasi_static # F0 - k_roof y_frame (N): no reward for a mean shift (the line env's docstring)
    preview_m: [2.0, 4.0, 6.0]   # m ahead: static elasticity from the line database
    section_progress: true       # share of the episode done (the horizon is known)
    span_length: true            # the span the measured position is in (the line database)
    displacement_reference: run_in  # head/frame displacement from their mean over the run-in's second half
    wave_speed_ratio: true       # speed / design contact-wire wave speed (the line database's tension and wire)
    position_error_m: 0.1        # m, std at each balise (assumption: a balise fix reads to about 0.1 m)
    odometry_error_pct: 0.1      # %, std of the odometer's scale error between balises (assumption: wheel odometry with slip/slide correction)
    balise_spacing_m: 500.0      # m (assumption: balise groups a few hundred metres apart)
    actuator_ranges:             # per-episode draws between the default and the harsh preset (assumption: no sourced figures)
      lag_s: [0.005, 0.020]      # s
      delay_s: [0.0, 0.010]      # s
      sensor_noise_N: [1.0, 5.0] # N
  monitor_kwargs: {info_keywords: [episode_force_std_N]}
  learning_rate: 0.0003
  buffer_size: 100000
  batch_size: 256
  gamma: 0.95
  train_freq: 1
  gradient_steps: 2              # per vector step of 2 envs: one update per transition, as with one env
  learning_starts: 2000
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: {net_arch: [128, 128]}
cpvt:
  algo: td3
  vec_env: batched               # the native vector env (cpvt_env.envs.vector on Batch)
  eval_freq: 10000
  eval_episodes: 2
  checkpoint_freq: 10000
  residual:
    speeds_kmh: [190.0, 220.0, 250.0, 280.0, 310.0, 340.0]  # km/h; linear in speed between (30 km/h apart: assumption)
    scale: 0.3                   # residual at most 30 N with the default ±100 N actuator (as the shipped one)
    fit_seed: 1000
    fit_iterations: 15
