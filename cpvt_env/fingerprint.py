"""Content hashes for caches: of source files, and of what defines an env's episodes.

A cache entry keyed by these never outlives a change of the code or of a config's
content: the source hash covers every ``.py`` file given, and the env content holds
the resolved configs (not their names or where they were read from).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

_DIGESTS: dict[tuple, str] = {}


def package_files(module) -> list[Path]:
    """Every ``.py`` file of the package ``module`` (its directory, recursively), sorted."""
    root = Path(module.__file__).parent
    return sorted(root.rglob("*.py"))


def source_digest(files) -> str:
    """sha256 (16 hex digits) over the files' paths (from their common root's name on) and
    bytes, computed once per process for one list of files."""
    files = [Path(f) for f in files]
    key = tuple(str(f) for f in files)
    if key not in _DIGESTS:
        h = hashlib.sha256()
        for f in files:
            h.update(f"{f.parent.name}/{f.name}".encode())
            h.update(f.read_bytes())
        _DIGESTS[key] = h.hexdigest()[:16]
    return _DIGESTS[key]


def without_source(obj):
    """``obj`` (nested dicts and lists) without the ``_source`` keys that config loading adds
    (where a config was read: not its content)."""
    if isinstance(obj, dict):
        return {k: without_source(v) for k, v in obj.items() if k != "_source"}
    if isinstance(obj, (list, tuple)):
        return [without_source(v) for v in obj]
    return obj


# resolved configs an env keeps, by attribute (those an env does not have are left out)
ENV_CONTENT_ATTRS = ("line_cfgs", "line_weights", "cat_cfg", "pan_cfg", "sim_cfg", "actuator_preset", "actuator",
                     "perturbation")


def env_content(env) -> dict | None:
    """What defines the episodes of ``env`` as ``gym.make`` built it: its id, the keywords it was
    made with and its ``max_episode_steps`` (``env.spec``), and the resolved content of the configs
    it read (:data:`ENV_CONTENT_ATTRS`; on the CPVT model the vehicle and track configs too).
    ``None`` where that does not define them: an env without a spec (not made by ``gym.make``),
    or one with wrappers added after ``gym.make`` (``spec.additional_wrappers``)."""
    spec = getattr(env, "spec", None)
    if spec is None or getattr(spec, "kwargs", None) is None or getattr(spec, "additional_wrappers", ()):
        return None
    u = env.unwrapped
    out = {"id": spec.id, "kwargs": without_source(dict(spec.kwargs)), "max_episode_steps": spec.max_episode_steps}
    for name in ENV_CONTENT_ATTRS:
        if name == "actuator" and hasattr(u, "actuator_preset"):
            continue  # the line env's actuator is the last episode's draw around its preset: state, not content
        if hasattr(u, name):
            out[name] = without_source(getattr(u, name))
    if getattr(u, "vehicle", None) is not None:
        from .config import load_config

        for kind in ("vehicle", "track"):
            v = getattr(u, kind)
            out[kind] = without_source(v if isinstance(v, dict) else load_config(kind, v))
    return out


def runtime() -> dict:
    """The libraries and settings a simulation's numbers depend on besides this package's
    sources: numpy (random streams), scipy, numba and whether it compiles, gymnasium
    (seeding), the machine's architecture."""
    import platform

    import gymnasium
    import numba
    import numpy
    import scipy

    return {"numpy": numpy.__version__, "scipy": scipy.__version__, "numba": numba.__version__,
            "numba_jit": not numba.config.DISABLE_JIT, "gymnasium": gymnasium.__version__,
            "machine": platform.machine()}


def content_hash(obj) -> str:
    """sha256 (32 hex digits) of ``obj``'s canonical JSON (sorted keys). Only JSON types, numpy
    scalars and arrays and paths are encoded; anything else raises ``TypeError`` rather than
    being encoded by a ``repr`` that might not hold its content."""
    blob = json.dumps(obj, sort_keys=True, default=_jsonable)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


def _jsonable(v):
    import numpy as np

    if isinstance(v, (np.ndarray, np.generic)):
        return {"dtype": str(v.dtype), "value": v.tolist()} if isinstance(v, np.ndarray) else v.item()
    if isinstance(v, Path):
        return str(v)
    raise TypeError(f"cannot key a {type(v).__name__}")
