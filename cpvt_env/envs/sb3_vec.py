"""Stable-Baselines3 ``VecEnv`` over the native batched vector env, so that SB3 algorithms
(and ``cpvt train`` with ``vec_env: batched``) step N envs in one compiled call.

SB3's conventions: ``step_wait`` returns ``(obs, rewards, dones, infos)`` with one info
dict per env; a finished env is reset at once, its last observation in
``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` set when the
episode was cut by the section's end rather than terminated. That is the native
env's ``AutoresetMode.SAME_STEP``, so no step is lost or repeated.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .vector import ActivePantographVectorEnv


def _unbatch_info(infos: dict, i: int) -> dict:
    """Env ``i``'s info from Gymnasium's vector form (arrays with ``_key`` masks)."""
    out = {}
    for k, v in infos.items():
        if k.startswith("_"):
            continue
        mask = infos.get("_" + k)
        if mask is not None and not mask[i]:
            continue
        out[k] = _unbatch_info(v, i) if isinstance(v, dict) else v[i]
    return out


class BatchedVecEnv(VecEnv):
    """SB3 ``VecEnv`` adapter of :class:`~cpvt_env.envs.vector.ActivePantographVectorEnv`.

    Parameters: ``num_envs``; ``cpvt``: the coupled CPVT env instead of the CP one;
    ``env_class``: any sub-env class of the native vector env (the line env, say) instead;
    every other keyword is an env option. ``seed(s)`` seeds sub-env ``i`` with ``s + i`` at the
    next reset and ``set_options`` passes reset options, as SB3's own VecEnvs do.
    """

    def __init__(self, num_envs: int, cpvt: bool = False, env_class=None, **env_kwargs):
        from . import ActivePantographCPVTEnv

        if env_class is None and cpvt:
            env_class = ActivePantographCPVTEnv
        self.venv = ActivePantographVectorEnv(num_envs, env_class=env_class, **env_kwargs)
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions = None

    def reset(self):
        # SB3's seed() and set_options() fill self._seeds / self._options (one entry per env)
        seeds = list(self._seeds) if any(s is not None for s in self._seeds) else None
        obs, infos = self.venv.reset(seed=seeds, options=[dict(o) for o in self._options])
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [_unbatch_info(infos, i) for i in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs, -1)

    def step_wait(self):
        obs, rewards, terms, truncs, infos = self.venv.step(self._actions)
        dones = terms | truncs
        out = []
        for i in range(self.num_envs):
            if dones[i]:
                info = _unbatch_info(infos["final_info"], i)
                info["terminal_observation"] = infos["final_obs"][i]
                info["TimeLimit.truncated"] = bool(truncs[i] and not terms[i])
                self.reset_infos[i] = {k: v for k, v in _unbatch_info(infos, i).items()
                                       if k not in ("final_obs", "final_info")}
            else:
                info = _unbatch_info(infos, i)
            out.append(info)
        return obs, rewards.astype(np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv.envs[i], attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        for i in self._get_indices(indices):
            setattr(self.venv.envs[i], attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [getattr(self.venv.envs[i], method_name)(*method_args, **method_kwargs)
                for i in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]
