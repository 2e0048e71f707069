"""A native Gymnasium vector env: N active-pantograph envs whose physics advance in one
batched, compiled call (:class:`cpvt_env.simulation.Batch`, spread over the cores).

    envs = gymnasium.make_vec("cpvt_env/ActivePantograph-v0", num_envs=16,
                              vectorization_mode="vector_entry_point", speed_kmh=(250, 320))
    envs = gymnasium.make_vec("cpvt_env/ActivePantographLine-v0", num_envs=4,
                              vectorization_mode="vector_entry_point", span_length=True)

* Every sub-env is an :class:`~cpvt_env.envs.active_pantograph.ActivePantographEnv` (or the
  CPVT env, or :class:`~cpvt_env.envs.line_env.ActivePantographLineEnv` along generated
  lines) with the given options; sub-env ``i`` gives the same episode, bit for bit, as a
  single env with the matching seed (tests/test_vector_env.py, tests/test_line_vector_env.py),
  since each run's arithmetic is the single run's. Line runs change their stack of
  tension sections between chunks of steps; the batch follows each run's changes (the
  builds of the sections stay serial, in Python).
* Autoreset: ``AutoresetMode.SAME_STEP`` (``metadata["autoreset_mode"]``): a sub-env
  whose episode ends is reset within the same ``step``; the returned observation is
  the new episode's first, and ``info["final_obs"]``, ``info["final_info"]`` (with
  ``"_final_obs"``/``"_final_info"`` masks) hold the last one's, final metrics included.
* Seeding: ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i`` (a list seeds each);
  ``reset(options=...)`` passes the same options to every sub-env.
* Infos in Gymnasium's vector form (arrays with ``_key`` masks); the actuator and
  command histories of an episode's end, whose lengths differ between sub-envs,
  are object arrays.
* The run-ins after resets and the run-outs after episode ends are integrated
  batched as well.
"""

from __future__ import annotations

import warnings

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..errors import SimulationError
from ..simulation import Batch


RAGGED_KEYS = frozenset({"actuator_force_N_history", "command_N_history"})


class ActivePantographVectorEnv(VectorEnv):
    """``num_envs`` active-pantograph envs stepped together (see the module doc).

    Parameters: ``num_envs`` (>= 1); ``env_class`` (the single env's class, default
    :class:`~cpvt_env.envs.active_pantograph.ActivePantographEnv`); every other keyword is an
    option of the single env (its module docstring lists them).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, env_class=None, **env_kwargs):
        from .active_pantograph import ActivePantographEnv

        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a whole number >= 1, got {num_envs!r}")
        if env_kwargs.pop("render_mode", None) is not None:
            warnings.warn("render_mode: the vector env does not render; render a single env instead", UserWarning,
                          stacklevel=2)
        cls = env_class or ActivePantographEnv
        self.envs = [cls(**env_kwargs) for _ in range(int(num_envs))]
        self.num_envs = int(num_envs)
        e0 = self.envs[0]
        self.single_observation_space = e0.observation_space
        self.single_action_space = e0.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        if "render_fps" in e0.metadata:
            self.metadata = dict(self.metadata, render_fps=e0.metadata["render_fps"])
        self.spec = None
        self.render_mode = None
        self.layout = e0.layout
        self._batch = None

    # ------------------------------------------------------------------
    def _advance(self, n_steps: np.ndarray) -> list:
        """Batched physics: sub-env ``i`` advances ``n_steps[i]``; returns the errors per sub-env."""
        if self._batch is None:
            self._batch = Batch([e.sim for e in self.envs])
        else:
            for i, e in enumerate(self.envs):
                if self._batch.runs[i] is not e.sim:
                    self._batch.replace(i, e.sim)
        if not np.any(n_steps):
            return [None] * self.num_envs
        self._batch.advance(n_steps)
        err = [None] * self.num_envs
        for i, exc in self._batch.errors:
            err[i] = exc
        return err

    def _reset_envs(self, idx, seeds, options):
        """Reset the sub-envs ``idx`` (run-ins batched); ``options``: one dict for all, or a list
        with one per sub-env of ``idx``. Returns their (obs, info) in order."""
        n = np.zeros(self.num_envs, np.int64)
        opts = list(options) if isinstance(options, (list, tuple)) else [options] * len(idx)
        if len(opts) != len(idx) or not all(o is None or isinstance(o, dict) for o in opts):
            raise ValueError(f"options must be a dict (for every sub-env) or a list of {len(idx)} dicts, got {options!r}")
        for i, s, o in zip(idx, seeds, opts):
            n[i] = self.envs[i]._reset_begin(s, o)
        errs = self._advance(n)
        out = []
        for i in idx:
            if errs[i] is not None:
                raise SimulationError(f"sub-env {i}: run-in failed: {errs[i]}")
            out.append(self.envs[i]._reset_finish())
        return out

    def reset(self, *, seed=None, options=None):
        def whole(s):
            return not isinstance(s, (bool, np.bool_)) and isinstance(s, (int, np.integer))

        if seed is None:
            seeds = [None] * self.num_envs
        elif whole(seed):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        elif isinstance(seed, (list, tuple, np.ndarray)) and len(seed) == self.num_envs \
                and all(s is None or whole(s) for s in seed):
            seeds = [None if s is None else int(s) for s in seed]
        else:
            raise ValueError(f"seed must be a whole number, None or a list of {self.num_envs} whole numbers "
                             f"(or None), got {seed!r}")
        super().reset(seed=seeds[0] if whole(seed) else None)
        res = self._reset_envs(range(self.num_envs), seeds, options)
        infos = {}
        for i, (_, info) in enumerate(res):
            infos = self._add_info(infos, info, i)
        return np.stack([o for o, _ in res]), infos

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape[:1] != (self.num_envs,):
            raise ValueError(f"actions must have shape ({self.num_envs}, 1), got {actions.shape}")
        for e, a in zip(self.envs, actions):  # every action checked before any env changes
            e._check_action(a)
        k0 = [e._step_begin(a) for e, a in zip(self.envs, actions)]
        errs = self._advance(np.full(self.num_envs, self.envs[0].n_sub, np.int64))
        results = [None] * self.num_envs
        run_out = np.zeros(self.num_envs, np.int64)
        for i, e in enumerate(self.envs):
            if errs[i] is not None:
                results[i] = e._step_failed(errs[i])
            else:
                results[i] = e._step_finish(k0[i])
                run_out[i] = e._pending_run_out
        if np.any(run_out):
            errs = self._advance(run_out)
            for i in np.nonzero(run_out)[0]:
                info = results[i][4]
                if errs[i] is not None:
                    self.envs[i]._run_out_failed(info, errs[i])
                else:
                    self.envs[i]._complete_metrics(info)
        obs = np.empty((self.num_envs,) + self.single_observation_space.shape, self.single_observation_space.dtype)
        rewards = np.zeros(self.num_envs)
        terms = np.zeros(self.num_envs, bool)
        truncs = np.zeros(self.num_envs, bool)
        infos = {}
        done = []
        for i, (o, r, te, tr, info) in enumerate(results):
            obs[i], rewards[i], terms[i], truncs[i] = o, r, te, tr
            if te or tr:
                infos = self._add_info(infos, {"final_obs": o, "final_info": info}, i)
                done.append(i)
            else:
                infos = self._add_info(infos, info, i)
        if done:
            for i, (o, info) in zip(done, self._reset_envs(done, [None] * len(done), None)):
                obs[i] = o
                infos = self._add_info(infos, info, i)
        return obs, rewards, terms, truncs, infos

    def _add_info(self, vector_infos: dict, env_info: dict, env_num: int) -> dict:
        """Gymnasium's vector form, except that arrays whose length differs between episodes
        (the actuator and command histories at an episode's end) go into object arrays."""
        plain = {}
        for key, value in env_info.items():
            if key in RAGGED_KEYS and isinstance(value, np.ndarray):
                arr = vector_infos.get(key)
                if arr is None:
                    arr = np.full(self.num_envs, None, dtype=object)
                    vector_infos["_" + key] = np.zeros(self.num_envs, dtype=bool)
                arr[env_num] = value
                vector_infos[key] = arr
                vector_infos["_" + key][env_num] = True
            else:
                plain[key] = value
        return super()._add_info(vector_infos, plain, env_num)

    def __getstate__(self):  # the batch's typed list is rebuilt on the next step
        d = dict(self.__dict__)
        d["_batch"] = None
        return d

    def call(self, name: str, *args, **kwargs) -> tuple:
        """Call a method (or read an attribute) of every sub-env."""
        out = []
        for e in self.envs:
            attr = getattr(e, name)
            out.append(attr(*args, **kwargs) if callable(attr) else attr)
        return tuple(out)

    def get_attr(self, name: str) -> tuple:
        return tuple(getattr(e, name) for e in self.envs)

    def set_attr(self, name: str, values) -> None:
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        for e, v in zip(self.envs, values):
            setattr(e, name, v)

    def close_extras(self, **kwargs) -> None:
        for e in self.envs:
            e.close()
        self._batch = None

