# Benchmark suite: what a controller tuned on the nominal line meets in service.
name: robustness
description: harsh actuator, position error, catenary tolerances at their upper bound, track classes 1-6 (CPVT), and on realistic lines the harsh actuator and odometry error; 300 km/h
cases:
  - name: harsh_actuator
    env: cpvt_env/ActivePantograph-v0
    speeds_kmh: [300]                           # km/h; the headline speed of the results to reach
    actuator: harsh                             # -; 50 N, 20 ms lag, 10 ms delay, 5 N noise (env preset, assumption)
    env_kwargs: {}
    episodes: 3
  - name: position_error
    env: cpvt_env/ActivePantograph-v0
    speeds_kmh: [300]
    actuator: default
    env_kwargs: {position_error_m: 0.3}         # m rms; assumption: odometry between balises (GNSS is metre-level, realistic-lines.md)
    episodes: 3
  - name: catenary_tolerances
    env: cpvt_env/ActivePantograph-v0
    speeds_kmh: [300]
    actuator: default
    # per-episode uniform deviations at the upper bounds the robustness study used (docs/control.md):
    # spans +-2 %, droppers +-0.2 m, tensions +-3 %, steady arms +-20 % (assumptions: the sources give no distributions)
    env_kwargs: {catenary_perturbation: {span_length_pct: 2, dropper_shift_m: 0.2, tension_pct: 3, steady_arm_pct: 20}}
    episodes: 3
  - name: track_classes
    env: cpvt_env/ActivePantographCPVT-v0       # -; the coupled vehicle-track model
    speeds_kmh: [300]
    actuator: default
    track_classes: [1, 2, 3, 4, 5, 6]           # FRA classes, 1 worst (irregularity.py)
    env_kwargs: {}
    episodes: 2                                 # -; per class (assumption: six classes already give the spread)
  # the same on generated lines (cpvt_env/ActivePantographLine-v0, test line seeds 1000000..)
  - name: line_harsh_actuator
    env: cpvt_env/ActivePantographLine-v0
    speeds_kmh: [300]
    actuator: harsh                             # -; 50 N, 20 ms lag, 10 ms delay, 5 N noise (env preset, assumption)
    env_kwargs: {line: realistic, line_length_m: 3000.0, episode_m: 1000.0, run_in_m: 200.0}
    episodes: 3                                 # -; test lines
  - name: line_odometry
    env: cpvt_env/ActivePantographLine-v0
    speeds_kmh: [300]
    actuator: default
    # odometry between balises 500 m apart: 0.3 m std at each balise, 0.3 % scale error (up to about 1.5 m
    # before the next balise); assumptions, three times the training draws (configs/train/td3_residual_line.yaml)
    env_kwargs: {line: realistic, line_length_m: 3000.0, episode_m: 1000.0, run_in_m: 200.0,
                 position_error_m: 0.3, odometry_error_pct: 0.3, balise_spacing_m: 500.0}
    episodes: 3
