# rl-zoo3 config: td3_residual_line_qs.yaml with the policy trained over the base it runs over.
# The shipped line controller runs its policy over a feedforward table that keeps learning
# on-line (online_gain 0.1) at the row's own speed, while td3_residual_line_qs.yaml trained it
# over the schedule's fixed tables, 30 km/h apart and linear between, whose error is larger: at
# run time the correction it learned over-corrects (docs/control.md, "The correction halved").
# Here the base of training is the base of run time: the schedule's tables 10 km/h apart, and
# learning on-line under the policy (residual.online_gain) from each episode's start, as
# SB3Controller(online_gain=...) does. Everything else is td3_residual_line_qs.yaml's.
description: TD3 residual over the line-indexed ILC schedule learning on-line (as at run time), on randomised realistic lines (actuator and position error randomised), two line envs batched, quasi-static force target
cpvt_env/ActivePantographLine-v0:
  n_timesteps: 120000
  policy: MlpPolicy
  n_envs: 2                      # sub-envs of the native vector env, stepped in one batched call (this box: 2 cores)
  normalize: {norm_obs: true, norm_reward: false}  # observations only
  env_kwargs:
    line: realistic              # -; training lines: the env's line_seeds 0..999999 (test lines 1000000.. are refused)
    line_length_m: 2000.0        # m; shorter lines generate faster, room for run-in + episode + run-out
    episode_m: 1000.0            # m; kilometre episodes, as the realistic suite
    run_in_m: 200.0              # m
    speed_kmh: [195.0, 330.0]    # km/h, drawn per episode (the issue: 200-330)
    final_metrics: false         # training episodes skip the passive run-out
    target_force_N: quasi_static # F0 - k_roof y_frame (N): no reward for a mean shift (the line env's docstring)
    preview_m: [2.0, 4.0, 6.0]   # m ahead: static elasticity from the line database
    section_progress: true       # share of the episode done (the horizon is known)
    span_length: true            # the span the measured position is in (the line database)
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
    speeds_kmh: [190.0, 200.0, 210.0, 220.0, 230.0, 240.0, 250.0, 260.0, 270.0, 280.0, 290.0, 300.0, 310.0, 320.0, 330.0, 340.0]  # km/h; linear in speed between (10 km/h apart: assumption, a ninth of the 30 km/h grid's interpolation error if it is quadratic in the spacing)
    scale: 0.3                   # residual at most 30 N with the default ±100 N actuator (as the shipped one)
    fit_seed: 1000
    fit_iterations: 15
    online_gain: 0.1             # -; the base's on-line ILC gain, as the shipped expert runs it (feedforward-adaptive's, picked on training lines)
