# Benchmark suite: the default realistic line (stitched Re330-like sections with overlaps,
# non-identical spans and installation tolerances: configs/line/realistic.yaml).
# Every episode runs on a test line: line seeds 1000000.. (the training lines are 0..999999).
name: realistic
description: realistic line (stitched sections, overlaps, tolerances), CP model, default actuator, 250-325 km/h, 1 km episodes
cases:
  - name: realistic
    env: cpvt_env/ActivePantographLine-v0        # -; the pantograph running along generated lines
    speeds_kmh: [250, 275, 300, 325]            # km/h; the issue's range for the realistic suite
    actuator: default                           # -; env preset (assumption: no sourced actuator figures exist)
    env_kwargs:
      line: realistic                           # -; configs/line/realistic.yaml
      line_length_m: 3000.0                     # m; room for a 200 m run-in, 1 km episode and run-out anywhere on it
      episode_m: 1000.0                         # m; "kilometre episodes" (about two overlaps' worth of line per 2 km)
      run_in_m: 200.0                           # m; passive run-in before the controlled stretch
    episodes: 5                                 # -; test lines per speed (assumption: 5 lines show the worst case at modest cost)
