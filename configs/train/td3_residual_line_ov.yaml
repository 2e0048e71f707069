# rl-zoo3 config: TD3 residual policy over the line-indexed ILC feedforward schedule, trained
# on randomised realistic lines (cpvt_env/ActivePantographLine-v0). The schedule (one ILC
# table per span-length class of the line config, at each speed of `residual.speeds_kmh`,
# fitted on training lines from fit_seed before training) gives the span-indexed command;
# the policy adds a correction of at most `scale` x max_force_N and sees the feedforward
# command as an extra observation element.
# What the policy sees is what a train has: the measured force, head and frame motion, the
# actuator force, the speed, the measured position (odometry reset at balises, with its
# error) located in the line database: phase in the span, span length, static-elasticity
# preview ahead, and whether it is in an overlap and how far through it (overlap_position);
# and the share of the episode done.
# The force error it sees and is rewarded on is about the quasi-static target
# (target_force_N: quasi_static, the pantograph's force at its frame height, whose stretch
# mean is the passive mean by the force balance), so neither the schedule's ILC fit nor the
# reward asks for a mean shift.
# Otherwise td3_residual_line_qs.yaml (v2's recipe, pretrained-line's Re330-like expert): the
# overlap elements are the one change, so the two are compared seed for seed.
# Hyperparameters: the shipped catenary-env residual's (td3_residual_activepantograph.yaml).
description: TD3 residual over the line-indexed ILC schedule on randomised realistic lines (actuator and position error randomised), two line envs batched, quasi-static force target, with the overlap position observed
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
    overlap_position: true       # in_overlap and overlap_progress at the measured position (the line database's overlaps)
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
