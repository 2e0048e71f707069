"""A controller scheduled by catenary design: one trained expert per catenary, the expert picked
from what a train's line database records about the catenary it runs under.

A manifest (``scheduled.json``, JSON, no code) names the experts::

    {"kind": "catenary_scheduled", "feature": "nonuniformity_pct",
     "experts": [{"catenary": "re330_like", "model": "../pretrained_line_v2/model.policy.pt"},
                 {"catenary": "en50318", "model": "../pretrained_line_v3/model.policy.pt"}]}

``catenary``: the catenary config (name or path) the expert is for; ``model``: its safe model
files (``agents.safe_model``; a relative path is taken from the manifest's folder, never a pickle);
optional ``online_gain``: the expert's line schedule keeps learning on-line under its policy
(:class:`~cpvt_agents.line_schedule.AdaptiveLineSchedule`, as ``feedforward-adaptive``; not given
or null: the gain its training config's ``residual.online_gain`` names, none if it names none); optional
``base``: ``"schedule"`` (default) or ``"fitted"``, the policy over the ``feedforward`` baseline's
table fitted on the env's training lines at its speed (:class:`~cpvt_agents.sb3.SB3Controller`);
optional ``residual_gain``: the factor on the policy's correction at run time (a number in (0, 2];
default 1, as trained).

The schedule variable is the design catenary's static-elasticity non-uniformity over a span,
``(max - min) / (max + min)`` in % (EN 50119's measure; :func:`cpvt_env.elasticity.elasticity`):
14.5 % on the stitched Re330-like catenary, 41.5 % on the unstitched EN 50318 one. It is the
property that separates what the experts were trained on: the elasticity preview's amplitude
along a span (docs/control.md, "Why the policy costs points on the EN 50318 catenary"). An env's
catenary gets the expert whose catenary's non-uniformity is nearest (the first on a tie); a
catenary none of them was trained on gets the nearest one, which is an extrapolation.

An expert must have been trained on lines (or a catenary env) of the catenary design it is listed
for: its training run's ``config.yaml`` beside the model says which, and a model without one, or
listed for another design, is refused at load.

The expert has its own observation layout (env options), so the env must be built for it:
:meth:`ScheduledController.for_env` (``make_controller(name, env_id=..., env_kwargs=...)``)
returns the expert itself before the env is built, and then everything a user runs is that
expert's path, bit for bit. :meth:`ScheduledController.fit` on an env built already picks the
expert from the env's catenary and refuses an env whose layout is not the expert's.
"""

from __future__ import annotations

import inspect
import json
import math
from functools import lru_cache
from pathlib import Path

from cpvt_env import LINE_ENV_ID
from cpvt_env.errors import InputError

from .base import Controller

KIND = "catenary_scheduled"
FEATURE = "nonuniformity_pct"
# the env options that set which observation elements there are and what they mean
LAYOUT_OPTIONS = ("preview_m", "section_progress", "span_length", "wave_speed_ratio", "displacement_reference",
                  "preview_scale", "overlap_position")


@lru_cache(maxsize=32)
def _nonuniformity(key: str) -> float:
    from cpvt_env.elasticity import elasticity

    spec = json.loads(key)
    return float(elasticity(spec)[FEATURE])


def catenary_nonuniformity(catenary) -> float:
    """The static-elasticity non-uniformity (%) over a span of a catenary config (a name, a
    path or a validated mapping), cached per config."""
    if isinstance(catenary, dict):
        spec = {k: v for k, v in catenary.items() if not k.startswith("_")}
        spec["_source"] = str(catenary.get("_source") or "catenary=<dict>")
        return _nonuniformity(json.dumps(spec, sort_keys=True, default=str))
    return _nonuniformity(json.dumps(str(catenary)))


def _default(cls, option: str):
    """The default of a constructor option of ``cls`` (or of the first class in its MRO that
    names it: the CPVT env passes its options on to the catenary env's)."""
    for c in cls.__mro__:
        p = inspect.signature(c.__init__).parameters.get(option)
        if p is not None:
            return p.default
    raise KeyError(option)


ENV_IDS = (LINE_ENV_ID, "cpvt_env/ActivePantograph-v0", "cpvt_env/ActivePantographCPVT-v0")


def design_catenary(env_id: str, env_kwargs: dict | None):
    """The design catenary config of the env ``gym.make(env_id, **env_kwargs)`` would build:
    the catenary of its ``line`` option (the line env, where absent its default line; or
    ``cpvt_env/ActivePantograph-v0`` given ``line``, which builds the line env), or its
    ``catenary`` option (catenary envs). A line option that mixes catenaries is refused."""
    cats = env_catenaries(env_id, env_kwargs)
    _one_catenary([_catenary_label(c) for c in cats], "this line option")
    return cats[0]


def env_catenaries(env_id: str, env_kwargs: dict | None) -> list:
    """Every design catenary config the env ``gym.make(env_id, **env_kwargs)`` draws its
    episodes from: the catenaries of its ``line`` option's lines (a mix gives several), or its
    ``catenary`` option (catenary envs), in the option's order."""
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise InputError(f"env_kwargs must be a mapping of env options, got {type(env_kwargs).__name__}")
    kw = env_kwargs or {}
    if env_id not in ENV_IDS:
        raise InputError(f"env {env_id!r}: a scheduled controller runs on {', '.join(ENV_IDS)}")
    if env_id == LINE_ENV_ID or (env_id == ENV_IDS[1] and kw.get("line") is not None):
        from cpvt_env.envs.line_env import ActivePantographLineEnv, line_mix

        try:
            cfgs, _ = line_mix(kw.get("line", _default(ActivePantographLineEnv, "line")), None)
        except ValueError as exc:
            raise InputError(str(exc)) from None
        return [c["_catenary"] for c in cfgs]
    from cpvt_env.envs.active_pantograph import ActivePantographEnv

    return [kw.get("catenary", _default(ActivePantographEnv, "catenary"))]


def _catenary_label(catenary) -> str:
    """A catenary config's name (a loaded mapping's ``name``, or the name or path given)."""
    return str(catenary.get("name", "<dict>")) if isinstance(catenary, dict) else str(catenary)


def catenary_design(catenary) -> str:
    """A catenary config (name, path or mapping) as its validated content without its name,
    description, loader notes (``_`` keys) and number of spans (the model's length, not its
    design): equal for two configs of one design, in JSON."""
    from cpvt_env.config import load_config, validate_config

    cfg = (validate_config("catenary", catenary, str(catenary.get("_source") or "catenary=<dict>"))
           if isinstance(catenary, dict) else load_config("catenary", catenary))
    design = {k: v for k, v in cfg.items() if k not in ("name", "description") and not k.startswith("_")}
    design["spans"] = {k: v for k, v in design.get("spans", {}).items() if k != "number"}
    return json.dumps(design, sort_keys=True, default=str)


def _built_catenary(env):
    """The design catenary config of a built env (the line env's present line; the catenary env's
    ``catenary`` option, before any per-episode perturbation)."""
    from cpvt_env.envs import is_line_env

    u = env.unwrapped
    if is_line_env(u):
        _one_catenary(list(u.catenaries), "this env's line option")
        return u.line_cfgs[0]["_catenary"]
    return u.cat_cfg


def _one_catenary(names: list, where: str) -> None:
    """Refuses, in one line, a line option whose lines run on more than one catenary."""
    names = list(dict.fromkeys(names))
    if len(names) > 1:
        raise InputError(f"line: a scheduled controller runs on lines of one catenary; {where} mixes "
                         f"{', '.join(names)}")


MANIFEST_KEYS = {"kind", "feature", "experts", "description"}
EXPERT_KEYS = {"catenary", "model", "online_gain", "base", "residual_gain"}


def _relative_to(base: Path, value: str) -> Path:
    p = Path(value)
    return p if p.is_absolute() else (base / p).resolve()


def _optional_gain(path, entry: dict, i: int, key: str, check):
    """``entry[key]`` checked by ``check`` (None where not given or null); a one-line
    :class:`InputError` naming the manifest and the entry otherwise."""
    value = entry.get(key)
    if value is None:
        return None
    try:
        return check(value, f"experts[{i}].{key}")
    except ValueError as exc:
        raise InputError(f"{path}: {exc}") from None


def read_manifest(path: Path) -> list[dict]:
    """The experts of a ``scheduled.json``: each ``{"catenary", "model", "online_gain", "base", "residual_gain"}``
    with ``model`` (and a ``catenary`` given as a ``.yaml`` path) resolved from the manifest's
    folder, ``online_gain`` and ``residual_gain`` None and ``base`` "schedule" where not given; one-line
    :class:`InputError` on anything else."""
    from .line_feedforward import check_online_gain
    from .line_schedule import BASES
    from .sb3 import check_residual_gain

    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: not a readable scheduled-controller manifest ({type(exc).__name__})") from None
    if not isinstance(data, dict) or data.get("kind") != KIND or data.get("feature") != FEATURE:
        raise InputError(f"{path}: a scheduled-controller manifest has kind {KIND!r} and feature {FEATURE!r}")
    unknown = sorted(set(data) - MANIFEST_KEYS)
    if unknown:
        raise InputError(f"{path}: unknown manifest key(s) {', '.join(map(repr, unknown))}; allowed: "
                         f"{', '.join(sorted(MANIFEST_KEYS))}")
    if not isinstance(data.get("description", ""), str):
        raise InputError(f"{path}: description must be a string")
    experts = data.get("experts")
    if not isinstance(experts, list) or not 1 <= len(experts) <= 16:
        raise InputError(f"{path}: experts must be a list of 1 to 16 {{catenary, model}} entries")
    out, base = [], Path(path).parent
    for i, e in enumerate(experts):
        if (not isinstance(e, dict) or not {"catenary", "model"} <= set(e) <= EXPERT_KEYS
                or not all(isinstance(e[k], str) and e[k] for k in ("catenary", "model"))):
            raise InputError(f"{path}: experts[{i}] must be {{\"catenary\": NAME, \"model\": PATH}} (two strings), "
                             "optionally with \"online_gain\", \"base\" and \"residual_gain\"")
        gain = _optional_gain(path, e, i, "online_gain", check_online_gain)
        rgain = _optional_gain(path, e, i, "residual_gain", check_residual_gain)
        base_kind = "schedule" if e.get("base") is None else e["base"]  # null: not given, as online_gain
        if base_kind not in BASES:
            raise InputError(f"{path}: experts[{i}].base must be one of {', '.join(BASES)}, got {base_kind!r}")
        cat = e["catenary"]
        if Path(cat).suffix in (".yaml", ".yml"):
            cat = str(_relative_to(base, cat))
        if cat in [o["catenary"] for o in out]:
            raise InputError(f"{path}: experts[{i}].catenary {e['catenary']!r} is another expert's already")
        out.append({"catenary": cat, "online_gain": gain, "base": base_kind, "residual_gain": rgain,
                    "model": _relative_to(base, e["model"])})
    return out


class ScheduledController(Controller):
    """Experts keyed by catenary design (see the module docstring). ``manifest``: the path of a
    ``scheduled.json``. The experts are :class:`~cpvt_agents.sb3.SB3Controller` (safe form only);
    ``features``: each expert's catenary non-uniformity (%), in the manifest's order."""

    name = "scheduled"

    def __init__(self, manifest: str | Path, label: str | None = None):
        from .safe_model import has_safe_form
        from .sb3 import SB3Controller

        self.manifest = Path(manifest)
        self.label = label or str(self.manifest)
        self.catenaries, self.experts, self.features = [], [], []
        for i, e in enumerate(read_manifest(self.manifest)):
            if not has_safe_form(e["model"]):
                raise InputError(f"{self.label}: experts[{i}].model: no model in the safe form at {e['model']} "
                                 "(STEM.policy.pt with STEM.json; a scheduled controller loads no pickle)")
            try:
                u = catenary_nonuniformity(e["catenary"])  # the config exists and has a finite elasticity
            except (InputError, ValueError, OSError, KeyError) as exc:
                raise InputError(f"{self.label}: experts[{i}].catenary: {str(exc).splitlines()[0]}") from None
            if not math.isfinite(u):
                raise InputError(f"{self.label}: experts[{i}].catenary: its elasticity non-uniformity is not finite")
            if u in self.features:
                j = self.features.index(u)
                raise InputError(f"{self.label}: experts[{i}].catenary {e['catenary']!r} has the non-uniformity of "
                                 f"experts[{j}] ({u:.2f} %): it would never be picked")
            try:
                expert = SB3Controller(e["model"], online_gain=e["online_gain"], base=e["base"],
                                       residual_gain=e["residual_gain"])
            except ValueError as exc:
                raise InputError(f"{self.label}: experts[{i}]: {exc}") from None
            _check_trained_on(expert, e["catenary"], f"{self.label}: experts[{i}]")
            self.catenaries.append(e["catenary"])
            self.experts.append(expert)
            self.features.append(u)
        self._active = None

    def select(self, catenary) -> int:
        """The index of the expert for a catenary config (name, path or mapping): the nearest
        non-uniformity, the first on a tie."""
        u = catenary_nonuniformity(catenary)
        if not math.isfinite(u):
            raise InputError(f"{self.label}: the catenary's elasticity non-uniformity is not finite ({u!r})")
        dist = [abs(u - f) for f in self.features]
        return dist.index(min(dist))

    def for_env(self, env_id: str, env_kwargs: dict | None = None) -> Controller:
        """The expert for the env ``gym.make(env_id, **env_kwargs)`` would build (``env_kwargs``:
        the case's own options, without the controller's): build the env with its
        ``env_options()``."""
        return self.experts[self.select(design_catenary(env_id, env_kwargs))]

    def env_options(self) -> dict:
        raise InputError(f"{self.label}: a scheduled controller's observation layout is its expert's, which depends "
                         "on the env's catenary: make_controller(name, env_id=ENV, env_kwargs=OPTIONS) or "
                         ".for_env(ENV, OPTIONS) gives the expert")

    def fit(self, env, seed: int = 0):
        """Picks the expert for the built env's catenary, checks the env has the expert's
        observation layout, and fits the expert there."""
        expert = self.experts[self.select(_built_catenary(env))]
        _check_layout(expert, env, self.label)
        self._active = expert.fit(env, seed)
        return self

    def reset(self) -> None:
        if self._active is not None:
            self._active.reset()

    def predict(self, obs):
        if self._active is None:
            raise RuntimeError(f"{self.label}: fit(env) first (it picks the expert for the env's catenary)")
        return self._active.predict(obs)


def _check_trained_on(expert, catenary, where: str) -> None:
    """Refuses, in one line, an expert listed for a catenary design its training run
    (``config.yaml`` beside the model: env id and options) never drew an episode from."""
    if expert.env_id is None:
        raise InputError(f"{where}.model: no training config (config.yaml) beside {expert.path}: which catenary "
                         "it was trained on cannot be checked")
    try:
        trained = env_catenaries(expert.env_id, expert.env_kwargs)
        designs = {catenary_design(c) for c in trained}
    except (InputError, ValueError, OSError) as exc:  # a catenary config that does not load (ConfigError)
        raise InputError(f"{where}.model: its training env's catenary: {str(exc).splitlines()[0]}") from None
    if catenary_design(catenary) not in designs:
        names = ", ".join(dict.fromkeys(_catenary_label(c) for c in trained))
        raise InputError(f"{where}: listed for catenary {catenary!r}, but its model was trained on {names} only")


def _check_layout(expert, env, label: str) -> None:
    """The built env's observation is the one the expert was trained on: the same length and the
    same observation options (``LAYOUT_OPTIONS``: which elements there are and what they mean;
    the force target is not among them, it differs between the line and the catenary envs)."""
    u = env.unwrapped
    want = expert.model.observation_space.shape[0] - (1 if expert.schedule is not None else 0)
    have = env.observation_space.shape[0]
    bad = [f"{have} observation elements, the expert {want}"] if have != want else []
    for opt in LAYOUT_OPTIONS:
        default = _default(type(u), opt)
        got, need = _layout_value(getattr(u, opt, default)), _layout_value(expert.env_kwargs.get(opt, default))
        if got != need:
            bad.append(f"{opt} {got!r}, the expert {need!r}")
    if bad:
        raise ValueError(f"{label}: this env is not built for the expert {expert.path} ({'; '.join(bad)}): build it "
                         "with make_controller(name, env_id=ENV, env_kwargs=OPTIONS).env_options()")


def _layout_value(v):
    return tuple(float(d) for d in v) if isinstance(v, (list, tuple)) else v
