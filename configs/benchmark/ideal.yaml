# Benchmark suite: today's EN 50318 setting, so that results before the realistic lines stay comparable.
name: ideal
description: EN 50318 catenary (10 identical spans), CP model, default actuator, 200-325 km/h, the two central spans
cases:
  - name: en50318
    env: cpvt_env/ActivePantograph-v0            # -; the CP model
    speeds_kmh: [200, 250, 275, 300, 325]       # km/h; the range the shipped controller was evaluated on (docs/control.md)
    actuator: default                           # -; env preset (assumption: no sourced actuator figures exist)
    env_kwargs: {}                              # the env's defaults: EN 50318 catenary and pantograph
    episodes: 3                                 # -; test seeds per row (assumption: 3 shows the spread at modest cost)
