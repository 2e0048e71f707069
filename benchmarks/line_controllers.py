"""Controllers on generated lines, a first look (docs/control.md, "On generated lines").

    python benchmarks/line_controllers.py pretrained,pid

Runs the passive baseline and each named controller (cpvt_agents names) for three 1 km
episodes of the `realistic` line at 300 km/h in cpvt_env/ActivePantographLine-v0, each
controller with the observation options it was trained with, and prints sigma of the
filtered contact force per episode and its change against passive.
"""

import sys
import warnings

import numpy as np

from cpvt_agents.registry import make_controller
from cpvt_env.envs.line_env import ActivePantographLineEnv

SEEDS = (1_000_001, 1_000_002, 1_000_003)  # env seeds (they draw the line seed, the speed range is fixed)


def main(names):
    warnings.simplefilter("ignore")
    res = {}
    for name in ["passive"] + names:
        ctl = make_controller(name)
        opts = {k: v for k, v in ctl.env_options().items() if k in ("actuator", "preview_m", "section_progress")}
        env = ActivePantographLineEnv(line="realistic", speed_kmh=300.0, episode_m=1000.0, **opts)
        sig = []
        for s in SEEDS:
            ctl.reset()
            obs, _ = env.reset(seed=s)
            while True:
                obs, _, te, tr, info = env.step(ctl.predict(obs))
                if te or tr:
                    break
            sig.append(info["metrics"]["std_N"])
        res[name] = np.array(sig)
        print(f"{name:<14} sigma N {np.round(sig, 2)}", flush=True)
    for name in names:
        ch = 100 * (res[name] / res["passive"] - 1)
        print(f"{name:<14} sigma change % {np.round(ch, 1)}  mean {ch.mean():+.1f}")


if __name__ == "__main__":
    main(sys.argv[1].split(",") if len(sys.argv) > 1 else ["pid"])
