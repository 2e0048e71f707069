"""A content-addressed cache of fitted feedforward tables.

The ILC fits (:class:`~cpvt_agents.feedforward.FeedforwardController`,
:class:`~cpvt_agents.line_feedforward.LineFeedforwardController` and what runs one: the
``feedforward``, ``feedforward+pid`` and ``feedforward-adaptive`` baselines, a line
schedule's refit on a catenary env, the residual's base fitted on the line, the schedule
grid of a residual training config) and the MPC's identification (:mod:`cpvt_agents.mpc`) are
constant work for a given env, seed and fit
setting: 15 episodes, about 100 s at 300 km/h on a line. Inside ``with fit_cache(DIR):`` a
fit is read from ``DIR`` when it was done before, and stored there otherwise.
``cpvt benchmark``, ``cpvt evaluate`` and ``cpvt train`` open such a block on
``--cache DIR``'s ``fits/`` (default ``$XDG_CACHE_HOME/cpvt_env/fits``; ``--no-cache``: none).

**The key** (:func:`fit_key`) is a hash of
- what defines the env's episodes (:func:`cpvt_env.fingerprint.env_content`): the env id,
  every keyword ``gym.make`` was given and its ``max_episode_steps``, and the resolved
  content of the line, catenary, pantograph, simulation (and vehicle, track) configs and of
  the actuator preset;
- the fit's seed and every parameter the fit reads (the controller's ``fit_params()``: its
  settings, what ``fit`` set from the env, e.g. the classes, the lead and the limit, and
  where the methods its ILC runs are defined, so a subclass that overrides one is not
  given its parent's table);
- the package version, a hash of the sources of ``cpvt_env`` and ``cpvt_agents``, and the
  versions of numpy, scipy, numba (and whether it compiles) and gymnasium and the machine
  architecture (:func:`cpvt_env.fingerprint.runtime`), so that an entry never outlives a
  change of the simulator, of the fit or of the numbers underneath.

Not cached (computed every time): an env that ``gym.make`` did not build (no ``env.spec``),
one with wrappers added after ``gym.make``, and an option that is not plain data. The key
holds every option, including those that cannot change a fit (``final_metrics``, say): one
more option can only cost a miss, never give another fit's table. The cache assumes that
the env has not been changed after it was made (the commands build their envs themselves).

An entry is a ``.npz`` of numbers only (read with ``allow_pickle=False``), written
atomically, so two processes storing one fit leave one whole file; a damaged or
mismatching entry is refitted and overwritten; a cache that cannot be written costs a
warning, not the fit. Outside a ``fit_cache`` block nothing is read or written. Entries
are never deleted: remove the directory to reclaim the space (12 kB per line fit).
"""

from __future__ import annotations

import contextlib
import contextvars
import warnings
from pathlib import Path

import numpy as np

_DIR: contextvars.ContextVar = contextvars.ContextVar("cpvt_fit_cache", default=None)
FITS = "fits"  # the fits' folder in a command's cache directory (the passive runs are in its passive/)


@contextlib.contextmanager
def fit_cache(directory):
    """Within the block, fits are read from and stored in ``directory`` (``None``: no cache)."""
    token = _DIR.set(None if directory is None else Path(directory))
    try:
        yield
    finally:
        _DIR.reset(token)


def fit_cache_in(cache_dir):
    """The ``fit_cache`` block of a command's cache directory (``--cache DIR``): its ``fits/``;
    ``None``: no cache."""
    return fit_cache(None if cache_dir is None else Path(cache_dir) / FITS)


def active_dir() -> Path | None:
    """The cache directory of the enclosing ``fit_cache`` block, or ``None``."""
    return _DIR.get()


def fit_key(kind: str, env, seed: int, params: dict) -> str | None:
    """The content hash of a fit (see the module doc); ``None`` when the env cannot be keyed."""
    import cpvt_agents
    import cpvt_env
    from cpvt_env.fingerprint import content_hash, env_content, package_files, runtime, source_digest

    content = env_content(env)
    if content is None:
        return None
    code = source_digest(package_files(cpvt_env) + package_files(cpvt_agents))
    try:
        return content_hash({"kind": kind, "env": content, "seed": int(seed), "params": params,
                             "version": cpvt_env.__version__, "code": code, "runtime": runtime()})
    except TypeError:  # an option that cannot be keyed for sure (not plain data): not cached
        return None


def cached_fit(kind: str, env, seed: int, params: dict, compute, shapes: dict) -> dict:
    """The arrays of a fit: ``compute()`` (a dict of arrays) outside a ``fit_cache`` block or on a
    miss (then stored), else the stored ones. ``shapes`` (name: shape) are those a fit of
    ``params`` gives; an entry whose arrays differ, or that cannot be read, is refitted."""
    directory = active_dir()
    key = fit_key(kind, env, seed, params) if directory is not None else None
    if key is None:
        return compute()
    path = directory / f"{kind}-{key}.npz"
    if path.is_file():
        try:
            with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as d:
                arrays = {name: np.array(d[name]) for name in shapes}
            if all(arrays[n].shape == tuple(s) and np.all(np.isfinite(arrays[n])) for n, s in shapes.items()):
                return arrays
        except Exception:  # noqa: BLE001 - a damaged or foreign entry is refitted
            pass
    arrays = compute()
    from cpvt_env.io import write_npz

    try:
        directory.mkdir(parents=True, exist_ok=True)
        write_npz(path, **arrays)
    except OSError as exc:  # a read-only or full cache costs the next run the fit, not this one its result
        warnings.warn(f"fit cache: could not store {path} ({exc.strerror or exc}); the fit is used uncached",
                      RuntimeWarning, stacklevel=2)
    return arrays
