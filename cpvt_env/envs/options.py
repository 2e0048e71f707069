"""One validation layer for every option of ``ActivePantographEnv``: type,
finiteness, range, unknown keys of dict options, and index-like options checked
against the model (``actuator_stage`` against the pantograph's stages), before
anything is built. Errors are one line, name the option and say what is allowed.

``EnvOptionError`` is an ``InputError``, so a ``ValueError`` (what Gymnasium users and the
existing tests expect from a bad env option) and one of the project's errors
(so the CLI reports it as a one-line user error, exit 2).
"""

from __future__ import annotations

import math
import numbers
import os

import numpy as np

from ..errors import InputError

ACTUATOR_PRESET_NAMES = ("default", "ideal", "harsh")
REWARD_KEYS = ("force", "loss", "effort")
TARGET_NAMES = ("passive_mean", "static_uplift", "en50367")
# catenary_perturbation: key -> (largest allowed value, why)
PERTURBATION_LIMITS = {
    "span_length_pct": (99.0, "a span length must stay positive"),
    "dropper_shift_m": (math.inf, ""),
    "tension_pct": (99.0, "a wire tension must stay positive"),
    "steady_arm_pct": (100.0, "a steady arm's stiffness must stay non-negative"),
}
TRACK_CLASSES = range(1, 7)


class EnvOptionError(InputError):
    """A bad ``ActivePantographEnv`` option."""


def _real(name, v, *, positive=False, nonneg=False, allow_none=False):
    if v is None and allow_none:
        return None
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        kind = "a complex number" if isinstance(v, complex) else f"{type(v).__name__} {v!r}"
        raise EnvOptionError(f"{name} must be a real number, got {kind}")
    v = float(v)
    if not math.isfinite(v):
        raise EnvOptionError(f"{name} must be finite, got {v!r}")
    if positive and not v > 0:
        raise EnvOptionError(f"{name} must be positive, got {v!r}")
    if nonneg and v < 0:
        raise EnvOptionError(f"{name} must be >= 0, got {v!r}")
    return v


def _int(name, v, lo=None, hi=None, what=""):
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise EnvOptionError(f"{name} must be an integer{what}, got {type(v).__name__} {v!r}")
    v = int(v)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        rng = f"{lo}..{hi}" if hi is not None else f">= {lo}"
        raise EnvOptionError(f"{name} must be in {rng}{what}, got {v}")
    return v


def _bool(name, v):
    import numpy as np

    if not isinstance(v, (bool, np.bool_)):
        raise EnvOptionError(f"{name} must be true or false, got {v!r}")
    return bool(v)


def _config_spec(name, v, allow_none=False):
    if v is None and allow_none:
        return
    if not isinstance(v, (str, os.PathLike, dict)):
        raise EnvOptionError(f"{name} must be a config NAME, a path or a config dict, got {type(v).__name__} {v!r}")


def _n_stages(pantograph) -> int:
    from ..config import load_config, validate_config

    cfg = pantograph if isinstance(pantograph, dict) else None
    if cfg is None:
        cfg = load_config("pantograph", pantograph)
    elif "stages" not in cfg:
        cfg = validate_config("pantograph", cfg, "pantograph=<dict>")
    return len(cfg["stages"])


DISPLACEMENT_REFERENCES = ("start", "run_in")
PREVIEW_SCALES = ("span_mean", "line_rms")


def check_preview_scale(v, preview_m) -> str:
    """The ``preview_scale`` option: ``"span_mean"`` (each preview element is the static
    elasticity ahead minus its span's mean, over that mean) or ``"line_rms"`` (the same,
    divided by its rms along the whole line or catenary, from the line database: unit rms
    on every catenary). A scale other than the default needs ``preview_m``: with no preview
    there is nothing to scale, and it is refused rather than ignored."""
    if not isinstance(v, str) or v not in PREVIEW_SCALES:
        raise EnvOptionError(f"preview_scale must be one of {', '.join(PREVIEW_SCALES)}, got {v!r}")
    if v != "span_mean" and not preview_m:
        raise EnvOptionError(f"preview_scale={v!r} scales the preview elements; give preview_m (distances in m) too")
    return v


def preview_rms(elasticity, span_mean, preview_scale: str) -> float:
    """The divisor ``preview_scale`` puts on the preview elements: 1 for ``"span_mean"``; for
    ``"line_rms"`` the rms of the relative deviation ``(elasticity - span_mean) / span_mean``
    over the samples given (arrays of one shape, or a scalar mean)."""
    if preview_scale != "line_rms":
        return 1.0
    return float(np.sqrt(np.mean(((elasticity - span_mean) / span_mean) ** 2)))


def check_displacement_reference(v) -> str:
    """The ``displacement_reference`` option: ``"start"`` (the observed head and frame
    displacements are from the static state at the episode's start) or ``"run_in"`` (from
    their mean over the passive run-in)."""
    if not isinstance(v, str) or v not in DISPLACEMENT_REFERENCES:
        raise EnvOptionError(f"displacement_reference must be one of {', '.join(DISPLACEMENT_REFERENCES)}, got {v!r}")
    return v


def validate_env_options(opts: dict, *, n_stages: int | None = None, vehicle: bool | None = None) -> dict:
    """Checks the env options in ``opts`` (the constructor's arguments; absent ones are
    not checked) and returns them normalised (floats, tuples). ``n_stages`` defaults to
    the number of stages of ``opts["pantograph"]``; ``vehicle`` to whether
    ``opts["vehicle"]`` is set. Raises :class:`EnvOptionError`."""
    out = dict(opts)
    if vehicle is None:
        vehicle = opts.get("vehicle") is not None
    if "speed_kmh" in opts:
        s = opts["speed_kmh"]
        if isinstance(s, (tuple, list)):
            if len(s) != 2:
                raise EnvOptionError(f"speed_kmh must be a number or a (low, high) range of two numbers, "
                                     f"got {len(s)} values {list(s)!r}")
            lo, hi = (_real(f"speed_kmh[{i}]", x, positive=True) for i, x in enumerate(s))
            if lo > hi:
                raise EnvOptionError(f"speed_kmh range ({lo:g}, {hi:g}): low must not exceed high")
            out["speed_kmh"] = (lo, hi)
        else:
            out["speed_kmh"] = _real("speed_kmh", s, positive=True)
    for k in ("catenary", "pantograph", "simulation", "track"):
        if k in opts:
            _config_spec(k, opts[k])
    if "vehicle" in opts:
        _config_spec("vehicle", opts["vehicle"], allow_none=True)
    if "actuator" in opts:
        a = opts["actuator"]
        if isinstance(a, dict):
            raise EnvOptionError(f"actuator must be a preset name ({', '.join(ACTUATOR_PRESET_NAMES)}), got a dict; "
                                 "set other values with max_force_N, lag_s, delay_s and sensor_noise_N")
        if not isinstance(a, str) or a not in ACTUATOR_PRESET_NAMES:
            raise EnvOptionError(f"actuator must be one of {', '.join(ACTUATOR_PRESET_NAMES)}, got {a!r}")
    for k in ("max_force_N", "lag_s", "delay_s", "sensor_noise_N"):
        if k in opts:
            out[k] = _real(k, opts[k], positive=k == "max_force_N", nonneg=True, allow_none=True)
    if "actuator_stage" in opts:
        if n_stages is None:
            n_stages = _n_stages(opts.get("pantograph", "en50318"))
        out["actuator_stage"] = _int("actuator_stage", opts["actuator_stage"], 0, n_stages - 1,
                                     f" (0 = head .. {n_stages - 1} = frame of this {n_stages}-stage pantograph)")
    if "control_hz" in opts:
        out["control_hz"] = _real("control_hz", opts["control_hz"], positive=True)
    if "target_force_N" in opts:
        t = opts["target_force_N"]
        if isinstance(t, str):
            if t not in TARGET_NAMES:
                raise EnvOptionError(f"target_force_N must be a number or one of {', '.join(TARGET_NAMES)}, got {t!r}")
        else:
            out["target_force_N"] = _real("target_force_N", t)
    if opts.get("reward_weights") is not None:
        w = opts["reward_weights"]
        if not isinstance(w, dict):
            raise EnvOptionError(f"reward_weights must be a dict with keys among {', '.join(REWARD_KEYS)}, got {w!r}")
        unknown = sorted(set(map(str, w)) - set(REWARD_KEYS))
        if unknown:
            raise EnvOptionError(f"reward_weights: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(REWARD_KEYS)})")
        out["reward_weights"] = {k: _real(f"reward_weights.{k}", v) for k, v in w.items()}
        for k, v in out["reward_weights"].items():
            if v < 0:
                raise EnvOptionError(f"reward_weights.{k} must be >= 0 (a negative weight rewards the {k} term "
                                     f"instead of penalising it), got {v:g}")
    if "reward_filter_hz" in opts:
        out["reward_filter_hz"] = _real("reward_filter_hz", opts["reward_filter_hz"], positive=True, allow_none=True)
    for k in ("first_span", "last_span"):
        if opts.get(k) is not None:
            out[k] = _int(k, opts[k], 1)
    if opts.get("first_span") is not None and opts.get("last_span") is not None and opts["last_span"] < opts["first_span"]:
        raise EnvOptionError(f"last_span ({opts['last_span']}) must be >= first_span ({opts['first_span']})")
    if "preview_m" in opts:
        p = opts["preview_m"]
        if isinstance(p, (str, bytes, dict)) or not hasattr(p, "__iter__"):
            raise EnvOptionError(f"preview_m must be a list of distances in m, got {p!r}")
        out["preview_m"] = tuple(_real(f"preview_m[{i}]", d) for i, d in enumerate(p))
    for k in ("section_progress", "final_metrics", "span_length", "wave_speed_ratio", "overlap_position"):
        if k in opts:
            out[k] = _bool(k, opts[k])
    if "displacement_reference" in opts:
        check_displacement_reference(opts["displacement_reference"])
    if "preview_scale" in opts:
        check_preview_scale(opts["preview_scale"], opts.get("preview_m"))
    if "position_error_m" in opts:
        out["position_error_m"] = _real("position_error_m", opts["position_error_m"], nonneg=True)
    if opts.get("catenary_perturbation") is not None:
        cp = opts["catenary_perturbation"]
        if not isinstance(cp, dict):
            raise EnvOptionError(f"catenary_perturbation must be a dict with keys among {sorted(PERTURBATION_LIMITS)}")
        unknown = sorted(set(map(str, cp)) - set(PERTURBATION_LIMITS))
        if unknown:
            raise EnvOptionError(f"catenary_perturbation keys must be among {sorted(PERTURBATION_LIMITS)}, "
                                 f"got unknown {', '.join(unknown)}")
        for k, v in cp.items():
            x = _real(f"catenary_perturbation.{k}", v, nonneg=True)
            hi, why = PERTURBATION_LIMITS[k]
            if x > hi:
                raise EnvOptionError(f"catenary_perturbation.{k} = {x:g} must be <= {hi:g} ({why})")
    if "track_class" in opts:
        tc = opts["track_class"]
        seq = (tc,) if isinstance(tc, numbers.Integral) and not isinstance(tc, bool) else tc
        if isinstance(seq, (str, bytes, dict)) or not hasattr(seq, "__iter__") or not len(seq):
            raise EnvOptionError(f"track_class must be a class 1..6 or a non-empty list of them, got {tc!r}")
        out["track_class"] = tuple(_int("track_class" if seq is not tc else f"track_class[{i}]", c, 1, 6,
                                        " (FRA class 1 worst .. 6 best)") for i, c in enumerate(seq))
    if "render_mode" in opts and opts["render_mode"] not in (None, "rgb_array", "human"):
        raise EnvOptionError(f"render_mode must be None, 'rgb_array' or 'human', got {opts['render_mode']!r}")
    if "pantographs" in opts:
        out["pantographs"] = _int("pantographs", opts["pantographs"], 1)
    if "spacing_m" in opts:
        out["spacing_m"] = _real("spacing_m", opts["spacing_m"], nonneg=True)
        if out.get("pantographs", 1) > 1 and out["spacing_m"] <= 0:
            raise EnvOptionError(f"spacing_m must be a positive number of metres with several pantographs, "
                                 f"got {opts['spacing_m']!r}")
    if "controlled_pantograph" in opts and opts["controlled_pantograph"] not in ("leading", "trailing"):
        raise EnvOptionError(f"controlled_pantograph must be 'leading' or 'trailing', got {opts['controlled_pantograph']!r}")
    if vehicle and out.get("pantographs", 1) != 1:
        raise EnvOptionError("pantographs: the CPVT id carries one pantograph (several run on the CP id)")
    return out
