# Benchmark suite: identical spans of every catenary design. The CP model on each catenary
# config in configs/catenary/, 10 identical spans (the `ideal` setting), and the realistic
# line's catenary as a regular line (configs/line/re330_regular.yaml), so that a controller
# can be scored on catenaries, and on a line layout, it was not trained on.
# The shipped pretrained-line has experts for re330_like and en50318 only; the other three
# get the expert of the nearest static-elasticity non-uniformity (agents/pretrained_line/README.md).
name: catenaries
description: every catenary config (EN 50318, Re250-like with and without stitch wires, Re330-like with and without) on 10 identical spans (CP model, the two central spans), and the Re330-like catenary as a regular line (1 km episodes); default actuator, 250-325 km/h
cases:
  - name: en50318
    env: cpvt_env/ActivePantograph-v0            # -; the CP model
    speeds_kmh: [250, 275, 300, 325]            # km/h; the realistic suite's range
    actuator: default                           # -; env preset (assumption: no sourced actuator figures exist)
    env_kwargs: {catenary: en50318}             # configs/catenary/en50318.yaml (the ideal suite's)
    episodes: 3                                 # -; test seeds per row (assumption: as the ideal suite)
  - name: re250_like
    env: cpvt_env/ActivePantograph-v0
    speeds_kmh: [250, 275, 300, 325]
    actuator: default
    env_kwargs: {catenary: re250_like}          # configs/catenary/re250_like.yaml (the paper's catenary, no stitch wire)
    episodes: 3
  - name: re250_stitched_like
    env: cpvt_env/ActivePantograph-v0
    speeds_kmh: [250, 275, 300, 325]
    actuator: default
    env_kwargs: {catenary: re250_stitched_like} # configs/catenary/re250_stitched_like.yaml
    episodes: 3
  - name: re330_like
    env: cpvt_env/ActivePantograph-v0
    speeds_kmh: [250, 275, 300, 325]
    actuator: default
    env_kwargs: {catenary: re330_like}          # configs/catenary/re330_like.yaml (the realistic lines' catenary)
    episodes: 3
  - name: re330_like_unstitched
    env: cpvt_env/ActivePantograph-v0
    speeds_kmh: [250, 275, 300, 325]
    actuator: default
    env_kwargs: {catenary: re330_like_unstitched}  # configs/catenary/re330_like_unstitched.yaml
    episodes: 3
  - name: re330_regular_line
    env: cpvt_env/ActivePantographLine-v0       # -; the pantograph running along generated lines
    speeds_kmh: [250, 275, 300, 325]
    actuator: default
    env_kwargs:
      line: re330_regular                       # -; configs/line/re330_regular.yaml: identical 60 m spans, no tolerances
      line_length_m: 3000.0                     # m; as the realistic suite
      episode_m: 1000.0                         # m; as the realistic suite
      run_in_m: 200.0                           # m; as the realistic suite
    episodes: 3                                 # -; seeds per speed (assumption: 3, as the catenary cases; the line has no tolerances, a seed draws only the start and the sensor noise)
