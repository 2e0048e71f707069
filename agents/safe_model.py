"""Model files that are data, not code.

An SB3 ``.zip`` and a ``vecnormalize.pkl`` are pickles: loading one runs
whatever code its author put in it. The safe form of a model ``STEM.zip`` is
three files beside it:

* ``STEM.policy.pt``: the policy's ``state_dict`` (tensors) and the observation
  and action bounds, written with ``torch.save`` and read with
  ``torch.load(..., weights_only=True)`` (tensors, numbers, strings, lists and
  dicts only: no code);
* ``STEM.json``: the settings that rebuild the network (algorithm, policy alias,
  constructor arguments; classes only from a fixed list of names);
* ``STEM.norm.npz`` (with observation normalisation): the ``VecNormalize``
  statistics and settings (``obs_rms`` mean/var/count, ``ret_rms``, ``clip_obs``,
  ``clip_reward``, ``gamma``, ``epsilon``, ``norm_obs``, ``norm_reward``),
  read with ``np.load(..., allow_pickle=False)``.

``load_policy`` rebuilds the SB3 policy class from the JSON and loads the state
dict into it; its ``predict`` is the one ``model.predict`` calls, so actions are
bit-identical to those of the pickled model (checked for the shipped model).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cpvt_env.errors import InputError

FORMAT = "cpvt-safe-model"
VERSION = 1
ALGOS = ("sac", "td3", "ppo")


class UnsafeModelError(InputError):
    """A model that exists only as a pickle (SB3 zip, vecnormalize.pkl) and was not trusted."""


class DamagedModelError(InputError):
    """A safe model file that cannot be read (truncated, garbage, wrong format)."""


def _classes():
    import torch
    from stable_baselines3.common import torch_layers

    acts = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Softplus", "Identity")
    names = {f"torch.nn.{a}": getattr(torch.nn, a) for a in acts}
    names.update({f"torch.optim.{o}": getattr(torch.optim, o) for o in ("Adam", "AdamW", "SGD", "RMSprop")})
    names.update({f"stable_baselines3.common.torch_layers.{c}": getattr(torch_layers, c)
                  for c in ("FlattenExtractor", "NatureCNN", "CombinedExtractor")})
    return names


def _encode(value, classes_by_obj):
    if isinstance(value, type):
        if value not in classes_by_obj:
            raise ValueError(f"class {value.__module__}.{value.__qualname__} is not one the safe format allows")
        return {"__class__": classes_by_obj[value]}
    if isinstance(value, dict):
        return {str(k): _encode(v, classes_by_obj) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_encode(v, classes_by_obj) for v in value]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.generic):
        return value.item()
    raise ValueError(f"value {value!r} of type {type(value).__name__} cannot be stored as data")


def _decode(value, classes, where):
    if isinstance(value, dict):
        if set(value) == {"__class__"}:
            name = value["__class__"]
            if name not in classes:
                raise DamagedModelError(f"{where}: class {name!r} is not one the safe format allows")
            return classes[name]
        return {k: _decode(v, classes, where) for k, v in value.items()}
    if isinstance(value, list):
        return [_decode(v, classes, where) for v in value]
    return value


def stem_of(path) -> Path:
    """``run/model.zip``, ``run/model.policy.pt``, ``run/model.json`` or ``run/model`` -> ``run/model``."""
    p = Path(path)
    name = p.name
    for suf in (".policy.pt", ".norm.npz", ".zip", ".json"):
        if name.endswith(suf):
            return p.with_name(name[: -len(suf)])
    return p


def safe_files(stem) -> dict:
    stem = Path(stem)
    return {"policy": stem.with_name(stem.name + ".policy.pt"), "settings": stem.with_name(stem.name + ".json"),
            "norm": stem.with_name(stem.name + ".norm.npz")}


def has_safe_form(path) -> bool:
    f = safe_files(stem_of(path))
    return f["policy"].is_file() and f["settings"].is_file()


# ----------------------------------------------------------------------------- normalisation
def norm_arrays(vec_normalize) -> dict:
    vn = vec_normalize
    return {"format": np.array(FORMAT), "version": np.array(VERSION),
            "obs_mean": np.asarray(vn.obs_rms.mean, np.float64), "obs_var": np.asarray(vn.obs_rms.var, np.float64),
            "obs_count": np.array(float(vn.obs_rms.count)), "ret_mean": np.asarray(vn.ret_rms.mean, np.float64),
            "ret_var": np.asarray(vn.ret_rms.var, np.float64), "ret_count": np.array(float(vn.ret_rms.count)),
            "clip_obs": np.array(float(vn.clip_obs)), "clip_reward": np.array(float(vn.clip_reward)),
            "gamma": np.array(float(vn.gamma)), "epsilon": np.array(float(vn.epsilon)),
            "norm_obs": np.array(bool(vn.norm_obs)), "norm_reward": np.array(bool(vn.norm_reward))}


NORM_KEYS = ("obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count", "clip_obs", "clip_reward",
             "gamma", "epsilon", "norm_obs", "norm_reward")


def load_norm(path) -> dict:
    """The statistics of ``STEM.norm.npz`` as a dict (no pickle); ``DamagedModelError`` if unreadable."""
    path = Path(path)
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as d:
            out = {k: d[k] for k in NORM_KEYS}
    except Exception as exc:  # noqa: BLE001 - OSError, BadZipFile, KeyError, ValueError from a damaged file
        raise DamagedModelError(f"{path}: not a readable normalisation file ({type(exc).__name__}: {exc})") from None
    out = {k: (v.item() if v.ndim == 0 and k not in ("ret_mean", "ret_var") else v) for k, v in out.items()}
    if out["obs_mean"].shape != out["obs_var"].shape or not np.all(np.isfinite(out["obs_var"])) \
            or np.any(out["obs_var"] < 0):
        raise DamagedModelError(f"{path}: inconsistent normalisation statistics (obs_mean/obs_var)")
    return out


def apply_norm(vec_normalize, norm: dict) -> None:
    """Sets a ``VecNormalize``'s statistics from ``load_norm``'s dict (for resuming)."""
    vn = vec_normalize
    vn.obs_rms.mean, vn.obs_rms.var, vn.obs_rms.count = (norm["obs_mean"].copy(), norm["obs_var"].copy(),
                                                         float(norm["obs_count"]))
    vn.ret_rms.mean, vn.ret_rms.var, vn.ret_rms.count = (np.asarray(norm["ret_mean"], np.float64).copy(),
                                                         np.asarray(norm["ret_var"], np.float64).copy(),
                                                         float(norm["ret_count"]))
    vn.clip_obs, vn.clip_reward = float(norm["clip_obs"]), float(norm["clip_reward"])
    vn.gamma, vn.epsilon = float(norm["gamma"]), float(norm["epsilon"])
    vn.norm_obs, vn.norm_reward = bool(norm["norm_obs"]), bool(norm["norm_reward"])


# ----------------------------------------------------------------------------- save / load
def save_safe(model, stem, vec_normalize=None, extra: dict | None = None) -> dict:
    """Writes ``STEM.policy.pt``, ``STEM.json`` and (with ``vec_normalize``) ``STEM.norm.npz``
    atomically; returns the paths. ``ValueError`` if the policy uses a class the format
    does not list (then only the SB3 zip exists)."""
    from cpvt_env.io import torch_save, write_json, write_npz

    algo = type(model).__name__.lower()
    if algo not in ALGOS:
        raise ValueError(f"the safe format stores SAC, TD3 or PPO models, not {type(model).__name__}")
    alias = next((a for a, c in type(model).policy_aliases.items() if type(model.policy) is c), None)
    if alias is None:
        raise ValueError(f"policy class {type(model.policy).__name__} is not one of {type(model).__name__}'s aliases")
    params = dict(model.policy._get_constructor_parameters())
    obs_space, act_space = params.pop("observation_space"), params.pop("action_space")
    params.pop("lr_schedule", None)
    classes_by_obj = {c: n for n, c in _classes().items()}
    kwargs = _encode(params, classes_by_obj)
    import torch

    for name, space in (("observation", obs_space), ("action", act_space)):
        if type(space).__name__ != "Box":
            raise ValueError(f"the safe format stores Box spaces, not {type(space).__name__} ({name})")
    files = safe_files(stem)
    blob = {"format": FORMAT, "version": VERSION,
            "state_dict": {k: v.detach().cpu().clone() for k, v in model.policy.state_dict().items()},
            "observation_low": torch.from_numpy(np.asarray(obs_space.low).copy()),
            "observation_high": torch.from_numpy(np.asarray(obs_space.high).copy()),
            "action_low": torch.from_numpy(np.asarray(act_space.low).copy()),
            "action_high": torch.from_numpy(np.asarray(act_space.high).copy())}
    import stable_baselines3

    settings = {"format": FORMAT, "version": VERSION, "algo": algo, "policy": alias, "policy_constructor": kwargs,
                "observation_dtype": str(obs_space.dtype), "action_dtype": str(act_space.dtype),
                "num_timesteps": int(model.num_timesteps), "sb3_version": stable_baselines3.__version__,
                "normalized": vec_normalize is not None, **(extra or {})}
    torch_save(blob, files["policy"])
    if vec_normalize is not None:
        write_npz(files["norm"], **norm_arrays(vec_normalize))
    write_json(files["settings"], settings)  # last: its presence means the set is complete
    return files


def load_settings(path) -> dict:
    files = safe_files(stem_of(path))
    try:
        settings = json.loads(files["settings"].read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DamagedModelError(f"{files['settings']}: not a readable model settings file ({exc})") from None
    if not isinstance(settings, dict) or settings.get("format") != FORMAT or settings.get("algo") not in ALGOS:
        raise DamagedModelError(f"{files['settings']}: not a {FORMAT} settings file")
    if settings.get("version") != VERSION:
        raise DamagedModelError(f"{files['settings']}: format version {settings.get('version')!r}, "
                                f"this code reads {VERSION}")
    return settings


def load_policy(path):
    """Rebuilds the policy of the safe model at ``path`` (any of its files, or the
    ``.zip`` beside them); returns ``(policy, settings, norm or None)``."""
    import gymnasium as gym
    import stable_baselines3 as sb3
    import torch

    files = safe_files(stem_of(path))
    settings = load_settings(path)
    try:
        blob = torch.load(files["policy"], map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - truncated, garbage, or something the weights-only loader refuses
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DamagedModelError(f"{files['policy']}: not a readable weights file ({msg[:200]})") from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise DamagedModelError(f"{files['policy']}: not a {FORMAT} weights file")
    Algo = getattr(sb3, settings["algo"].upper())
    if settings.get("policy") not in Algo.policy_aliases:
        raise DamagedModelError(f"{files['settings']}: unknown policy {settings.get('policy')!r}")
    kwargs = _decode(settings.get("policy_constructor") or {}, _classes(), files["settings"])
    obs_space = gym.spaces.Box(blob["observation_low"].numpy(), blob["observation_high"].numpy(),
                               dtype=np.dtype(settings["observation_dtype"]))
    act_space = gym.spaces.Box(blob["action_low"].numpy(), blob["action_high"].numpy(),
                               dtype=np.dtype(settings["action_dtype"]))
    try:
        policy = Algo.policy_aliases[settings["policy"]](obs_space, act_space, lambda _: 0.0, **kwargs)
        policy.load_state_dict(blob["state_dict"], strict=True)
    except (TypeError, ValueError, RuntimeError, KeyError) as exc:
        msg = str(exc).strip().splitlines()[0]
        raise DamagedModelError(f"{files['policy']}: weights do not fit the network in "
                                f"{files['settings'].name} ({msg[:200]})") from None
    policy.set_training_mode(False)
    policy.to("cpu")
    norm = None
    if settings.get("normalized"):
        if not files["norm"].is_file():
            raise DamagedModelError(f"{files['settings']}: normalised model, but {files['norm'].name} is missing")
        norm = load_norm(files["norm"])
    return policy, settings, norm


def refuse_pickle(path, what: str = "model") -> None:
    raise UnsafeModelError(
        f"{path}: no safe model files ({stem_of(path).name}.policy.pt, .json) beside it; loading an SB3 zip or "
        f"pickle can run arbitrary code, so it needs --trust-pickle (trust_pickle=True) for a {what} you trust")
