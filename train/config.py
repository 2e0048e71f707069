"""The training config: an rl-zoo3 hyperparameter file with cpvt's additions.

A file in ``configs/train/`` is what ``python -m rl_zoo3.train --conf-file`` reads:
one top-level key per env id holding rl-zoo3's keys (``n_timesteps``, ``policy``,
``n_envs``, ``normalize``, ``env_kwargs``, ``policy_kwargs``, ``noise_type``,
``noise_std``, ``monitor_kwargs``, and the algorithm's constructor arguments). rl-zoo3
ignores the other top-level keys, which hold cpvt's additions:

* ``description``: one line, listed by ``cpvt configs train``;
* ``cpvt``: ``algo`` (sac, td3, ppo: rl-zoo3 takes it as ``--algo``), ``vec_env``
  (dummy, subproc, batched), ``eval_freq``, ``eval_episodes``, ``checkpoint_freq``,
  ``save_replay_buffer`` and ``residual`` (the feedforward schedule fitted before
  training, see ``agents/residual.py``; rl-zoo3 trains such a config without it).

``load_train_config`` converts that into the flat form ``cpvt train`` works with and
writes to a run's ``config.yaml`` (keys of :data:`TRAIN_SCHEMA`); a file already in the
flat form (``algo:`` at the top) is read as it is.
"""

from __future__ import annotations

import ast

from cpvt_env.config import (AnyMapping, Bool, Int, Num, NumList, Optional, Str, check_section, read_yaml_file,
                             resolve_path, _display)
from cpvt_env.errors import ConfigError

POS = Num(gt=0.0)
TRAIN_SCHEMA = {
    "description": Optional(Str(), ""),
    "algo": Str(choices=("sac", "td3", "ppo")),
    "env_id": Str(),
    "env_kwargs": Optional(AnyMapping(), {}),
    "n_envs": Int(ge=1),
    "vec_env": Str(choices=("dummy", "subproc", "batched")),
    "normalize_obs": Bool(),
    "n_timesteps": Int(ge=1),
    "policy": Str(),
    "hyperparams": Optional(AnyMapping(), {}),
    "policy_kwargs": Optional(AnyMapping(), {}),
    "eval_freq": Int(ge=1),
    "eval_episodes": Int(ge=1),
    "checkpoint_freq": Int(ge=1),
    # also store the replay buffer (SAC, TD3) with each checkpoint, so --resume continues with it
    # (size: buffer_size x (2 x observation + action + 3) x 4 bytes; off by default for that reason)
    "save_replay_buffer": Optional(Bool(), False),
    # residual policy over an ILC feedforward schedule fitted at these speeds before training
    "residual": Optional({
        "speeds_kmh": NumList(POS, min_len=1, increasing=True),
        "scale": Num(gt=0.0, le=2.0),
        "fit_seed": Optional(Int(ge=0), 1000),
        "fit_iterations": Optional(Int(ge=1), 15),
        # line schedules: the base keeps learning on-line under the policy in training, as at run time
        "online_gain": Optional(Num(ge=0.0), None),
    }, None),
}

# cpvt's section of an rl-zoo3 file
CPVT_SECTION = {
    "algo": Str(choices=("sac", "td3", "ppo")),
    "vec_env": Optional(Str(choices=("dummy", "subproc", "batched")), "dummy"),
    "eval_freq": Optional(Int(ge=1), 10000),
    "eval_episodes": Optional(Int(ge=1), 2),
    "checkpoint_freq": Optional(Int(ge=1), 20000),
    "save_replay_buffer": Optional(Bool(), False),
    "residual": TRAIN_SCHEMA["residual"],
}
# rl-zoo3 keys that are not constructor arguments of the algorithm
ZOO_KEYS = ("n_timesteps", "policy", "n_envs", "normalize", "env_kwargs", "policy_kwargs", "monitor_kwargs")
# rl-zoo3 keys cpvt train does not implement (it would silently train something else)
ZOO_UNSUPPORTED = ("env_wrapper", "vec_env_wrapper", "callback", "frame_stack", "replay_buffer_class",
                   "replay_buffer_kwargs")


def _literal_call(text: str, where: str):
    """rl-zoo3 writes ``policy_kwargs``/``normalize`` as Python text (``dict(net_arch=[64, 64])``,
    which it ``eval``s). Read here without eval: literals and ``dict(...)`` of literals only."""
    try:
        node = ast.parse(text, mode="eval").body
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
            return {kw.arg: ast.literal_eval(kw.value) for kw in node.keywords}
        return ast.literal_eval(node)
    except (SyntaxError, ValueError, TypeError):
        raise ConfigError(f"{where}: {text!r} is not a literal mapping (dict(key=value, ...) of numbers, strings, "
                          "lists; classes such as activation_fn are not supported)") from None


def from_zoo(data: dict, shown: str) -> dict:
    """The flat training config of an rl-zoo3 hyperparameter file with a ``cpvt`` section."""
    env_ids = [k for k in data if k not in ("description", "cpvt")]
    if len(env_ids) != 1:
        raise ConfigError(f"{shown}: needs exactly one env-id section (rl-zoo3 format), found "
                          f"{env_ids or 'none'}")
    env_id = env_ids[0]
    if "cpvt" not in data:
        raise ConfigError(f"{shown}: cpvt: missing section (cpvt.algo: sac, td3 or ppo; see train/config.py)")
    extra = check_section(data["cpvt"], CPVT_SECTION, f"{shown}: cpvt")
    zoo = data[env_id]
    if not isinstance(zoo, dict):
        raise ConfigError(f"{shown}: {env_id}: expected a mapping of rl-zoo3 hyperparameters")
    where = f"{shown}: {env_id}"
    for k in ZOO_UNSUPPORTED:
        if k in zoo:
            raise ConfigError(f"{where}.{k}: rl-zoo3 key that cpvt train does not implement")
    for k in ("n_timesteps", "policy"):
        if k not in zoo:
            raise ConfigError(f"{where}.{k}: missing key")
    norm = zoo.get("normalize", False)
    if isinstance(norm, str):
        norm = _literal_call(norm, f"{where}.normalize")
    if isinstance(norm, dict):
        bad = set(norm) - {"norm_obs", "norm_reward", "gamma"}
        if bad or norm.get("norm_reward", True):
            raise ConfigError(f"{where}.normalize: cpvt train normalises observations only; use true, false or "
                              f"{{norm_obs: true, norm_reward: false}}, got {norm!r}")
        norm = bool(norm.get("norm_obs", True))
    elif norm is True:  # rl-zoo3's `true` normalises rewards too
        raise ConfigError(f"{where}.normalize: true also normalises rewards in rl-zoo3; write "
                          "{norm_obs: true, norm_reward: false} (cpvt train normalises observations only)")
    elif norm is not False:
        raise ConfigError(f"{where}.normalize: expected false or a mapping, got {norm!r}")
    pk = zoo.get("policy_kwargs") or {}
    if isinstance(pk, str):
        pk = _literal_call(pk, f"{where}.policy_kwargs")
    mk = zoo.get("monitor_kwargs") or {}
    if isinstance(mk, str):
        mk = _literal_call(mk, f"{where}.monitor_kwargs")
    if not isinstance(mk, dict) or set(mk) - {"info_keywords"}:
        raise ConfigError(f"{where}.monitor_kwargs: only info_keywords is supported, got {mk!r}")
    flat = {
        "description": data.get("description") or "",
        "algo": extra["algo"], "env_id": env_id, "env_kwargs": zoo.get("env_kwargs") or {},
        "n_envs": zoo.get("n_envs", 1), "vec_env": extra["vec_env"], "normalize_obs": norm,
        "n_timesteps": zoo["n_timesteps"], "policy": zoo["policy"],
        "hyperparams": {k: v for k, v in zoo.items() if k not in ZOO_KEYS},
        "policy_kwargs": pk,
        **{k: extra[k] for k in ("eval_freq", "eval_episodes", "checkpoint_freq", "save_replay_buffer", "residual")},
    }
    return check_section(flat, TRAIN_SCHEMA, f"{shown}:")


def load_train_config(name_or_path) -> dict:
    """A training config (NAME in configs/train/ or PATH), checked; one-line ``ConfigError``s."""
    path = resolve_path("train", name_or_path)
    shown = _display(path)
    data = read_yaml_file(path, shown)
    if data is None:
        raise ConfigError(f"{shown}: file is empty")
    if not isinstance(data, dict):
        raise ConfigError(f"{shown}: a train config must be a mapping, got {type(data).__name__}")
    if "algo" in data:  # the flat form (a run's config.yaml, older configs)
        cfg = check_section({k: v for k, v in data.items() if k != "_source"}, TRAIN_SCHEMA, f"{shown}:")
    else:
        cfg = from_zoo(data, shown)
    cfg["_source"] = shown
    return cfg
