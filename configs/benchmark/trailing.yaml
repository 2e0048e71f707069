# Benchmark suite: the trailing pantograph of a double-traction train, where current collection fails first.
name: trailing
description: two EN 50318 pantographs 200 m apart, the trailing one controlled (the leading one passive), 250-325 km/h
cases:
  - name: trailing_200m
    env: cpvt_env/ActivePantograph-v0
    speeds_kmh: [250, 300, 325]                 # km/h
    actuator: default
    env_kwargs: {pantographs: 2, spacing_m: 200.0, controlled_pantograph: trailing}   # m; 200 m as in the trailing study (docs/validation.md)
    pantograph: trailing                        # -; which pantograph the scorecard reports
    episodes: 3
  - name: trailing_line
    env: cpvt_env/ActivePantographLine-v0        # -; along generated lines
    speeds_kmh: [300]                           # km/h; the headline speed
    actuator: default
    env_kwargs: {line: realistic, line_length_m: 3000.0, episode_m: 1000.0, run_in_m: 200.0,
                 pantographs: 2, spacing_m: 200.0, controlled_pantograph: trailing}   # m; the realistic suite's episodes, 200 m as above
    pantograph: trailing
    episodes: 3                                 # -; test lines (assumption: 3 show the spread at modest cost)
