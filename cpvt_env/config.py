"""Loading and validation of the YAML configuration files in ``configs/``.

Each component kind (``catenary``, ``pantograph``, ``simulation``, ``validation``)
has a schema below. Loading checks every key against it and fails with a
one-line :class:`~cpvt_env.errors.ConfigError` that names the file and the
dotted key: unknown or missing keys, wrong types, non-positive masses, lengths,
tensions and stiffnesses, and droppers outside their span.

A config is returned as a plain nested ``dict`` (JSON-serialisable), with the
extra key ``_source`` holding the path it was read from.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .errors import ConfigError

CONFIG_KINDS = ("catenary", "pantograph", "simulation", "validation", "vehicle", "track", "bridge", "train", "line")


def config_root() -> Path:
    """Directory holding the bundled configs (override with ``CPVT_CONFIG_DIR``)."""
    env = os.environ.get("CPVT_CONFIG_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parent.parent / "configs"


# ----------------------------------------------------------------------------
# schema primitives
# ----------------------------------------------------------------------------
class Num:
    """A real number with optional bounds: ``gt`` (strict) or ``ge``."""

    def __init__(self, gt: float | None = None, ge: float | None = None, le: float | None = None):
        self.gt, self.ge, self.le = gt, ge, le

    def check(self, value: Any, where: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{where}: must be finite, got {value!r}")
        if self.gt is not None and not value > self.gt:
            raise ConfigError(f"{where}: must be > {self.gt:g}, got {value:g}")
        if self.ge is not None and not value >= self.ge:
            raise ConfigError(f"{where}: must be >= {self.ge:g}, got {value:g}")
        if self.le is not None and not value <= self.le:
            raise ConfigError(f"{where}: must be <= {self.le:g}, got {value:g}")
        return value


class Int:
    def __init__(self, ge: int | None = None):
        self.ge = ge

    def check(self, value: Any, where: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        if self.ge is not None and value < self.ge:
            raise ConfigError(f"{where}: must be >= {self.ge}, got {value}")
        return int(value)


class Bool:
    def check(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value


class Str:
    def __init__(self, choices: tuple[str, ...] | None = None):
        self.choices = choices

    def check(self, value: Any, where: str) -> str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        if self.choices is not None and value not in self.choices:
            raise ConfigError(f"{where}: must be one of {', '.join(self.choices)}; got {value!r}")
        return value


class NumList:
    """A list of numbers, each checked by ``item``; optionally strictly increasing."""

    def __init__(self, item: Num, min_len: int = 0, increasing: bool = False, length: int | None = None):
        self.item, self.min_len, self.increasing, self.length = item, min_len, increasing, length

    def check(self, value: Any, where: str) -> list[float]:
        if not isinstance(value, list):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        if len(value) < self.min_len:
            raise ConfigError(f"{where}: needs at least {self.min_len} entries, got {len(value)}")
        if self.length is not None and len(value) != self.length:
            raise ConfigError(f"{where}: needs exactly {self.length} entries, got {len(value)}")
        out = [self.item.check(v, f"{where}[{i}]") for i, v in enumerate(value)]
        if self.increasing and any(b <= a for a, b in zip(out, out[1:])):
            raise ConfigError(f"{where}: must be strictly increasing")
        return out


class ListOf:
    """A list of sections, each validated against ``schema``."""

    def __init__(self, schema: dict, min_len: int = 1):
        self.schema, self.min_len = schema, min_len

    def check(self, value: Any, where: str) -> list[dict]:
        if not isinstance(value, list):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        if len(value) < self.min_len:
            raise ConfigError(f"{where}: needs at least {self.min_len} entries, got {len(value)}")
        return [check_section(v, self.schema, f"{where}[{i}]") for i, v in enumerate(value)]


class AnyMapping:
    """A free-form mapping (e.g. algorithm hyperparameters passed on as keyword arguments)."""

    def check(self, value: Any, where: str) -> dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping, got {value!r}")
        return dict(value)


class Optional:
    """A key that may be absent (then ``default``) or null."""

    def __init__(self, spec: Any, default: Any = None):
        self.spec, self.default = spec, default


def check_section(data: Any, schema: dict, where: str) -> dict:
    """Validate ``data`` against ``schema``; ``where`` prefixes every message."""
    prefix = f"{where}." if not where.endswith(":") else f"{where} "
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {data!r}")
    for key in data:
        if key not in schema:
            raise ConfigError(f"{prefix}{key}: unknown key (allowed: {', '.join(schema)})")
    out: dict[str, Any] = {}
    for key, spec in schema.items():
        optional = isinstance(spec, Optional)
        inner = spec.spec if optional else spec
        if key not in data or data[key] is None:
            if optional:
                out[key] = spec.default
                continue
            raise ConfigError(f"{prefix}{key}: missing key")
        value = data[key]
        if isinstance(inner, dict):
            out[key] = check_section(value, inner, f"{prefix}{key}")
        else:
            out[key] = inner.check(value, f"{prefix}{key}")
    return out


# ----------------------------------------------------------------------------
# schemas
# ----------------------------------------------------------------------------
POS = Num(gt=0.0)
NONNEG = Num(ge=0.0)

WIRE = {
    "mass_per_length_kg_per_m": POS,
    "tension_N": POS,
    "bending_stiffness_Nm2": POS,
}

CATENARY_SCHEMA = {
    "name": Str(),
    "description": Optional(Str(), ""),
    "spans": {"number": Int(ge=3), "length_m": POS},
    "encumbrance_m": POS,
    "presag_mm": NONNEG,
    "contact_wire": WIRE,
    "messenger_wire": WIRE,
    "droppers": {
        "positions_m": NumList(POS, min_len=1, increasing=True),
        "stiffness_tension_N_per_m": POS,
        "stiffness_compression_N_per_m": NONNEG,
        "mass_kg": NONNEG,
        "clamp_mass_contact_kg": NONNEG,
        "clamp_mass_messenger_kg": NONNEG,
    },
    "steady_arm": {
        "stiffness_N_per_m": POS,
        "mass_kg": NONNEG,
        "static_load": Str(choices=("carried", "none")),
    },
    "messenger_support": {"stiffness_N_per_m": POS, "mass_kg": NONNEG},
    "damping": {
        "type": Str(choices=("rayleigh",)),
        "mass_coefficient_per_s": NONNEG,
        "stiffness_coefficient_s": NONNEG,
    },
    "irregular_spans": Optional({
        "span_lengths_m": Optional(NumList(POS)),
        "dropper_shifts_m": Optional(NumList(Num())),
        "steady_arm_scales": Optional(NumList(POS)),
    }),
    # a stitch (Y) wire at every interior support, centred on it (catenary.layout_from_config)
    "stitch_wire": Optional({
        "mass_per_length_kg_per_m": POS,
        "tension_N": POS,
        "bending_stiffness_Nm2": POS,
        "length_m": POS,  # clamp to clamp on the messenger
        "dropper_offsets_m": NumList(POS, min_len=1, increasing=True),  # stitch droppers' distances from the support
        "clamp_mass_kg": Optional(NONNEG, 0.0),  # per clamp, on the messenger
    }),
}

PANTOGRAPH_SCHEMA = {
    "name": Str(),
    "description": Optional(Str(), ""),
    "stages": ListOf({"mass_kg": POS, "stiffness_N_per_m": POS, "damping_Ns_per_m": NONNEG}),
    "static_uplift_N": POS,
    "aerodynamic": Optional(
        {
            "coefficients_N": NumList(Num(), length=3),
            "stage": Int(ge=1),
        }
    ),
}

SIMULATION_SCHEMA = {
    "time_step_s": POS,
    "element_length_m": POS,
    "spectral_radius": Num(ge=0.0, le=1.0),
    "contact_stiffness_N_per_m": POS,
    "start_offset_m": NONNEG,
    "analysis": {
        "first_span": Optional(Int(ge=1)),
        "last_span": Optional(Int(ge=1)),
    },
    "filter": {"cutoff_Hz": POS, "order": Int(ge=1), "zero_phase": Bool()},
}

RANGE = NumList(Num(), length=2)
VALIDATION_CASE = {
    "speed_kmh": POS,
    "mean_N": RANGE,
    "std_N": RANGE,
    "stat_max_N": RANGE,
    "stat_min_N": RANGE,
    "max_N": RANGE,
    "min_N": RANGE,
    "uplift_max_mm": RANGE,
    "loss_pct": RANGE,
}
VALIDATION_SCHEMA = {
    "standard": Str(),
    "catenary": Str(),
    "pantograph": Str(),
    "cases": ListOf(VALIDATION_CASE),
}

VEHICLE_SCHEMA = {
    "name": Str(),
    "description": Optional(Str(), ""),
    "car_body": {"mass_kg": POS, "pitch_inertia_kgm2": POS},
    "bogie": {"mass_kg": POS, "pitch_inertia_kgm2": POS},
    "wheelset": {"mass_kg": POS},
    "primary": {"stiffness_N_per_m": POS, "damping_Ns_per_m": NONNEG},
    "secondary": {"stiffness_N_per_m": POS, "damping_Ns_per_m": NONNEG},
    "bogie_centre_distance_m": POS,
    "wheelbase_m": POS,
    "pantograph_position_m": Num(),
    "wheel_rail_stiffness_N_per_m": POS,
}

TRACK_SCHEMA = {
    "name": Str(),
    "description": Optional(Str(), ""),
    "rail": {
        "youngs_modulus_Pa": POS,
        "second_moment_m4": POS,
        "area_m2": POS,
        "density_kg_per_m3": POS,
        "rails_lumped": Int(ge=1),
    },
    "support": {"spacing_m": POS, "stiffness_N_per_m": POS, "elements_per_bay": Int(ge=1)},
    "damping": {
        "type": Str(choices=("rayleigh",)),
        "mass_coefficient_per_s": NONNEG,
        "stiffness_coefficient_s": NONNEG,
    },
}

BRIDGE_SCHEMA = {
    "name": Str(),
    "description": Optional(Str(), ""),
    "length_m": POS,
    "spans": Optional(Int(ge=1), 1),
    "youngs_modulus_Pa": POS,
    "area_m2": POS,
    "second_moment_m4": POS,
    "density_kg_per_m3": POS,
}

# the training config's schema lives with the application that reads it: train/config.py (cpvt_train.config)

SCHEMAS = {
    "catenary": CATENARY_SCHEMA,
    "pantograph": PANTOGRAPH_SCHEMA,
    "simulation": SIMULATION_SCHEMA,
    "validation": VALIDATION_SCHEMA,
    "vehicle": VEHICLE_SCHEMA,
    "track": TRACK_SCHEMA,
    "bridge": BRIDGE_SCHEMA,
}


# ----------------------------------------------------------------------------
# loading
# ----------------------------------------------------------------------------
class _Loader(yaml.SafeLoader):
    """Safe loader that also reads exponents without a dot or sign (``2.4e6``, ``1e-4``)
    as floats, as YAML 1.2 does; PyYAML's 1.1 rules would make them strings."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                |[-+]?\.(?:inf|Inf|INF)
                |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


def resolve_path(kind: str, name_or_path: str | os.PathLike) -> Path:
    """A NAME resolves to ``configs/<kind>/NAME.yaml``; anything else is a path."""
    if kind not in CONFIG_KINDS:
        raise ConfigError(f"unknown config kind {kind!r}")
    text = str(name_or_path)
    looks_like_path = os.sep in text or "/" in text or text.endswith((".yaml", ".yml"))
    path = Path(text) if looks_like_path else config_root() / kind / f"{text}.yaml"
    if not path.is_file():
        if looks_like_path:
            raise ConfigError(f"{kind} config file not found: {text}")
        available = sorted(p.stem for p in (config_root() / kind).glob("*.yaml"))
        raise ConfigError(f"unknown {kind} config {text!r} (available: {', '.join(available) or 'none'})")
    return path


def _display(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def read_yaml_file(path: str | os.PathLike, shown: str | None = None):
    """The data of one YAML file through the project's safe loader; one-line
    ``ConfigError`` for an unreadable, non-UTF-8, binary or malformed file."""
    path = Path(path)
    shown = shown or _display(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{shown}: cannot read ({exc.strerror or exc})") from None
    if b"\x00" in raw:
        raise ConfigError(f"{shown}: binary file, not YAML text")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{shown}: not UTF-8 text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r})") from None
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{shown}:{line} invalid YAML ({getattr(exc, 'problem', exc)})") from None


def load_config(kind: str, name_or_path: str | os.PathLike) -> dict:
    """Load and validate one config of ``kind``; raises :class:`ConfigError`."""
    path = resolve_path(kind, name_or_path)
    shown = _display(path)
    data = read_yaml_file(path, shown)
    if data is None:
        raise ConfigError(f"{shown}: file is empty")
    return validate_config(kind, data, shown)


def validate_config(kind: str, data, shown: str) -> dict:
    """The schema and cross-key rules of ``kind`` on a dict (from a file or the Python
    API); ``shown`` names the origin in messages. Returns the checked copy."""
    if kind not in SCHEMAS:
        raise ConfigError(f"unknown config kind {kind!r}")
    if not isinstance(data, dict):
        raise ConfigError(f"{shown}: a {kind} config must be a mapping, got {type(data).__name__}")
    data = {k: v for k, v in data.items() if k != "_source"}
    cfg = check_section(data, SCHEMAS[kind], f"{shown}:")
    _check_semantics(kind, cfg, shown)
    cfg["_source"] = shown
    return cfg


def _check_semantics(kind: str, cfg: dict, shown: str) -> None:
    """Rules that involve more than one key."""
    if kind == "catenary":
        span = cfg["spans"]["length_m"]
        for i, x in enumerate(cfg["droppers"]["positions_m"]):
            if not 0.0 < x < span:
                raise ConfigError(
                    f"{shown}: droppers.positions_m[{i}] = {x:g} m lies outside the span (0, {span:g}) m"
                )
        _check_irregular_spans(cfg, shown)
        _check_stitch_wire(cfg, shown)
    elif kind == "pantograph":
        aero = cfg["aerodynamic"]
        if aero is not None and aero["stage"] > len(cfg["stages"]):
            raise ConfigError(
                f"{shown}: aerodynamic.stage = {aero['stage']} but there are only {len(cfg['stages'])} stages"
            )
    elif kind == "vehicle":
        if abs(cfg["pantograph_position_m"]) > cfg["bogie_centre_distance_m"] / 2 + cfg["wheelbase_m"]:
            raise ConfigError(f"{shown}: pantograph_position_m = {cfg['pantograph_position_m']:g} m lies beyond the car's wheels")
        if cfg["wheelbase_m"] >= cfg["bogie_centre_distance_m"]:
            raise ConfigError(f"{shown}: wheelbase_m must be shorter than bogie_centre_distance_m")
    elif kind == "simulation":
        a = cfg["analysis"]
        if a["first_span"] is not None and a["last_span"] is not None and a["last_span"] < a["first_span"]:
            raise ConfigError(f"{shown}: analysis.last_span must be >= analysis.first_span")
        check_filter_step(cfg, shown)
    elif kind == "validation":
        for i, case in enumerate(cfg["cases"]):
            for key, rng in case.items():
                if key != "speed_kmh" and rng[0] > rng[1]:
                    raise ConfigError(f"{shown}: cases[{i}].{key}: range lower bound exceeds upper bound")


def check_filter_step(sim_cfg: dict, shown: str, option: str = "time_step_s") -> None:
    """The analysis low-pass (``filter.cutoff_Hz``) must lie below the Nyquist frequency of
    the time step, ``time_step_s < 1 / (2 cutoff_Hz)``: above it the filter cannot be
    applied and the metrics would be of the unfiltered force (EN 50318 case at 300 km/h and
    25 ms: sigma 42.4 N of the unfiltered force, against 33.7 N filtered at the default 1 ms)."""
    dt, fc = sim_cfg["time_step_s"], sim_cfg["filter"]["cutoff_Hz"]
    if fc >= 0.5 / dt:
        sep = ": " if not shown.endswith(":") else " "
        raise ConfigError(
            f"{shown}{sep}{option} = {dt:g} s is too coarse for the {fc:g} Hz analysis low-pass (filter.cutoff_Hz): "
            f"it needs a time step below 1 / (2 x {fc:g} Hz) = {0.5 / fc:g} s")


def _check_irregular_spans(cfg: dict, shown: str) -> None:
    """Counts of the optional per-span deviations, and droppers still inside their spans."""
    irr = cfg.get("irregular_spans")
    if not irr:
        return
    n, n_d = cfg["spans"]["number"], len(cfg["droppers"]["positions_m"])
    for key, want in (("span_lengths_m", n), ("dropper_shifts_m", n * n_d), ("steady_arm_scales", n + 1)):
        if irr.get(key) is not None and len(irr[key]) != want:
            raise ConfigError(f"{shown}: irregular_spans.{key} needs {want} values, got {len(irr[key])}")
    from .catenary import span_layout

    starts, drops = span_layout(cfg)
    for s in range(n):
        row = np.concatenate([[starts[s]], drops[s], [starts[s + 1]]])
        if np.any(np.diff(row) <= 0):
            raise ConfigError(f"{shown}: irregular_spans: droppers of span {s + 1} leave their span or change order")


def _check_stitch_wire(cfg: dict, shown: str) -> None:
    """The optional stitch wire: shorter than every span (the stitches of neighbouring
    supports must not meet), its droppers inside it and between the support and the
    first messenger dropper on both sides of every support (at the anchors the same
    offsets carry messenger droppers, see catenary.layout_from_config)."""
    st = cfg.get("stitch_wire")
    if not st:
        return
    from .catenary import span_layout

    starts, drops = span_layout(cfg)
    spans = np.diff(starts)
    L, offs = st["length_m"], st["dropper_offsets_m"]
    n = len(spans)
    for s in sorted(range(n), key=lambda s: not 0 < s < n - 1):  # interior spans (two stitches) first
        span = spans[s]
        if L >= span:
            what = ("would overlap the stitch at the neighbouring support" if 0 < s < n - 1
                    else "is not shorter than the span")
            raise ConfigError(f"{shown}: stitch_wire.length_m = {L:g} m {what} (span {s + 1} is {span:g} m)")
    for j, o in enumerate(offs):
        if o >= 0.5 * L:
            raise ConfigError(f"{shown}: stitch_wire.dropper_offsets_m[{j}] = {o:g} m lies outside the stitch wire "
                              f"(its clamps are {0.5 * L:g} m from the support)")
    for s in range(n):
        first, last = drops[s][0] - starts[s], starts[s + 1] - drops[s][-1]
        gap = min(first, last)
        if offs[-1] >= gap:
            raise ConfigError(f"{shown}: stitch_wire.dropper_offsets_m[{len(offs) - 1}] = {offs[-1]:g} m reaches the "
                              f"first messenger dropper of span {s + 1} ({gap:g} m from its support)")


def override(cfg: dict, where: str, **values: Any) -> dict:
    """Return a copy of a validated config with top-level keys replaced and re-checked.

    Used for CLI overrides such as ``--dt``; ``where`` names the origin in messages.
    """
    out = dict(cfg)
    schema = SIMULATION_SCHEMA
    for key, value in values.items():
        if value is None:
            continue
        out[key] = schema[key].check(value, f"{where}")
    if "time_step_s" in values and values["time_step_s"] is not None:
        check_filter_step(out, where, "time step")
    return out
