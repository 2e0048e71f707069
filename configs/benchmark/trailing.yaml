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
