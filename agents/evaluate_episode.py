"""Run one episode of a controller and collect what an evaluation needs."""

from __future__ import annotations

import numpy as np

from cpvt_env.envs import is_line_env


def run_episode(env, controller, seed: int, options: dict | None = None) -> dict:
    """Returns ``{"metrics", "actuator_force_N", "command_N", "dt", "reward", "clipped", ...}`` of one
    episode (``options``: the env's reset options, e.g. the line env's ``line_seed``)."""
    controller.reset()
    obs, _ = env.reset(seed=seed, options=options)
    total = 0.0
    while True:
        obs, r, term, trunc, info = env.step(controller.predict(obs))
        total += r
        if term or trunc:
            break
    if term:
        raise RuntimeError(f"episode failed: {info.get('failure')}")
    if "metrics" not in info:
        from cpvt_env.errors import InputError

        raise InputError("final_metrics: an evaluation needs the episode's final metrics (final_metrics=True)"
                         + (f"; {info['failure']}" if "failure" in info else ""))
    u = env.unwrapped
    if is_line_env(u):
        tr = u.episode_trace()
        force, x, dt, section = tr["contact_force_N"], tr["x_m"], tr["dt"], tr["section"]
    else:
        h = u.sim.histories(u.controlled_index)  # the controlled pantograph's force and position
        force, x, dt, section = h["contact_force_N"], h["x_m"], u.system.dt, u.section
    return {"metrics": info["metrics"], "actuator_force_N": np.asarray(info["actuator_force_N_history"]),
            "command_N": np.asarray(info["command_N_history"]),
            "dt": dt, "reward": total, "clipped": info["action_clipped"],
            "max_force_N": u.actuator["max_force_N"], "raw_force_N": force,
            "section": section, "x_m": x}
