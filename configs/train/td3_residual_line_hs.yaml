# rl-zoo3 config: td3_residual_line_qs.yaml (pretrained-line-v2, the Re330-like expert of the
# shipped pretrained-line) with the speeds drawn up to 350 km/h instead of 330 km/h, and the
# schedule's grid every 20 km/h from 190 to 350 km/h instead of every 30 km/h to 340 km/h.
# assumption: the hypothesis under test (docs/control.md, "Where the line controllers lose at
# 325 km/h"): on validation lines v2's policy costs 1.0-1.6 points against its base at 325 km/h,
# near the top of its 195-330 km/h draw, and the interpolated 310/340 km/h table is 2.2 points
# below a table fitted at 325 km/h. 350 km/h stays below 70 % of the Re330-like contact wire's
# wave speed (EN 50119's limit; 0.525 of it at 300 km/h). Otherwise every value and its source as
# in td3_residual_line_qs.yaml.
# Outcome (seed 1, 2026-12-23; docs/control.md, "The selection on validation lines"): on validation
# lines 700000-700004 it scored 50.3 % (53.0 % at 325 km/h) against v2's 51.4 % (54.9 %): not
# shipped. Reproduce: OMP_NUM_THREADS=1 cpvt train --config td3_residual_line_hs --seed 1
description: TD3 residual over the line-indexed ILC schedule on randomised realistic lines (actuator and position error randomised), two line envs batched, quasi-static force target, speeds to 350 km/h, schedule every 20 km/h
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
    speed_kmh: [195.0, 350.0]    # km/h, drawn per episode (the issue: 200-330; to 350 so that 325 is inside the draw)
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
    speeds_kmh: [190.0, 210.0, 230.0, 250.0, 270.0, 290.0, 310.0, 330.0, 350.0]  # km/h; linear in speed between (20 km/h apart: assumption)
    scale: 0.3                   # residual at most 30 N with the default ±100 N actuator (as the shipped one)
    fit_seed: 1000
    fit_iterations: 15
