"""Realistic lines: a chain of anchored tension sections that meet at overlaps.

A *line config* (``configs/line/NAME.yaml``) names the wires and fittings by a
catenary config (``catenary: NAME``) and states the layout rules: the length of
a tension section, the design distribution of the span lengths with a
neighbour rule, the droppers per span, the stitch wire per span length, the
presag, the overlap geometry and the installation tolerances.
:func:`generate_line` turns a config, a seed and a length into a concrete
:class:`Line`: one :class:`~cpvt_env.layout.CatenaryLayout` per tension
section (the FE builder's input), the overlaps, and every realised deviation.

Conventions (all choices are stated where they are made):

* Masts are numbered along the line; the spans are drawn once for the whole
  line, so the sections that meet at an overlap share its masts exactly.
* Overlap of ``n`` spans over masts ``m0 .. mn``: section A (the earlier one)
  ends at its anchor ``mn``, section B starts at its anchor ``m0``. The crossing
  point is the middle of the overlap: mid-span of the middle span for odd
  ``n``, the middle mast for even ``n``. There both contact wires are at working
  height (plus presag); beyond it the out-of-running wire of A rises linearly to
  ``raise_at_support_m`` at the first mast after the crossing and then linearly
  (by position) to ``raise_at_anchor_m`` at its anchor. B is mirrored. Both
  sections carry their own droppers in the overlap spans, at the same design
  positions (their deviations are drawn separately).
* Heights are design contact-wire heights relative to the working height
  (m, up), at the supports and at every dropper: overlap rise + presag +
  (optionally) the realised height error. The line's two outer anchors are at
  working height (no neighbour section there).
* Contact-wire height error (``tolerances.contact_wire_height``): ``model: independent``
  (the default) draws one Gaussian value per interior support and dropper (the anchors
  at zero); ``model: psd`` draws one spatially correlated profile per section (each
  section is its own wire: the two wires of an overlap get independent profiles) and
  samples it at every support, anchors included, and dropper at their realised
  positions (see :func:`_correlated_profile`). Both clip to ``limit_m``.
* Random numbers: ``numpy.random.default_rng(SeedSequence(seed, spawn_key=(kind, ...)))``
  with one stream per kind (design, span tolerance, dropper positions, heights,
  tensions, steady arms) and, except for the design and the span tolerance,
  one sub-stream per section: switching one tolerance on does not change the
  draws of another, and the design (span lengths, dropper counts, stitch
  types) never depends on a tolerance.
"""

from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .config import (Int, ListOf, Num, NumList, Optional, Str, _display, check_section, load_config,
                     read_yaml_file, resolve_path)
from .errors import ConfigError, InputError
from .layout import CatenaryLayout, Stitch

POS = Num(gt=0.0)
NONNEG = Num(ge=0.0)
LENGTH_RANGE_M = (600.0, 60_000.0)  # m, the lengths generate_line accepts
# contact-wire height deviation: "independent" (one Gaussian draw per support and dropper) or
# "psd" (one spatially correlated random profile per section, sampled at its supports and droppers)
HEIGHT_MODELS = ("independent", "psd")
PROFILE_STEP_M = 0.5  # m; grid of the correlated height profile (linear interpolation between its nodes)


class IntChoices:
    """A non-empty list of distinct integers in ``lo..hi`` (a single integer is one choice)."""

    def __init__(self, lo: int, hi: int):
        self.lo, self.hi = lo, hi

    def check(self, value: Any, where: str) -> list[int]:
        items = value if isinstance(value, list) else [value]
        if not items:
            raise ConfigError(f"{where}: needs at least one entry")
        out = []
        for i, v in enumerate(items):
            w = f"{where}[{i}]" if isinstance(value, list) else where
            if isinstance(v, bool) or not isinstance(v, int):
                raise ConfigError(f"{w}: expected an integer, got {v!r}")
            if not self.lo <= v <= self.hi:
                raise ConfigError(f"{w}: must be in {self.lo}..{self.hi}, got {v}")
            out.append(int(v))
        if len(set(out)) != len(out):
            raise ConfigError(f"{where}: entries must be distinct")
        return out


LINE_SCHEMA = {
    "name": Str(),
    "description": Optional(Str(), ""),
    "catenary": Str(),  # catenary config NAME or PATH: wires, droppers, steady arms, damping
    "length_m": Num(ge=LENGTH_RANGE_M[0], le=LENGTH_RANGE_M[1]),  # default length of a generated line
    "sections": {
        "length_m": Optional(NumList(POS, length=2)),  # [min, max] design length of a tension section
        "spans": Optional(Int(ge=3)),  # or: a fixed number of spans per section
    },
    "spans": {
        "design_range_m": NumList(POS, length=2),
        "distribution": Str(choices=("discrete", "uniform_grid")),
        "values_m": Optional(NumList(POS, min_len=1, increasing=True)),  # discrete
        "probabilities": Optional(NumList(NONNEG, min_len=1)),  # discrete
        "grid_m": Optional(POS),  # uniform_grid: every multiple of grid_m from the range's lower end
        "repeat_probability": Optional(Num(ge=0.0, le=1.0), 0.0),
        "max_neighbour_ratio": Optional(Num(ge=1.0)),  # longer / shorter of two adjacent spans
    },
    "droppers": {
        "layout": Str(choices=("catenary", "rules")),
        "first_dropper_m": Optional(POS),  # rules: end dropper of a span end without a stitch wire
        "between": Optional(ListOf({"up_to_span_m": POS, "count": Int(ge=0)})),
    },
    "stitch": Optional({
        "rules": ListOf({
            "min_span_m": POS,
            "length_m": POS,
            "dropper_offsets_m": NumList(POS, min_len=1, increasing=True),
        }),
    }),
    "presag": {
        "mm": Optional(NONNEG),
        "fraction_of_span": Optional(Num(ge=0.0, le=0.01)),
        "definition": Str(choices=("parabola", "droppers")),
    },
    "overlaps": {
        "spans": IntChoices(3, 5),
        "raise_at_support_m": POS,
        "raise_at_anchor_m": POS,
    },
    "tolerances": Optional({
        "span_length_m": Optional(NumList(Num(), length=2)),
        "dropper_position_sigma_m": Optional(NONNEG),
        "contact_wire_height": Optional({
            "model": Optional(Str(choices=HEIGHT_MODELS), "independent"),
            "sigma_m": NONNEG,
            "correlation_length_m": Optional(POS),  # model psd: ell of the Gaussian-correlated profile
            "limit_m": Optional(POS),
        }),
        "tension_pct": Optional(Num(ge=0.0, le=20.0)),
        "steady_arm_scale_pct": Optional(Num(ge=0.0, le=90.0)),
    }),
}

# stream ids of the random generators (spawn_key[0]); never renumber: it would change every line
_STREAM = {"design": 0, "span_length": 1, "dropper_position": 2, "contact_wire_height": 3,
           "tension": 4, "steady_arm": 5}


# ----------------------------------------------------------------------------- loading
def load_line(name_or_path: str | os.PathLike, catenary: dict | None = None) -> dict:
    """Load and validate a line config; ``catenary`` (a validated catenary config) replaces
    the one the file names. Returns a plain dict with ``_source`` and ``_catenary``."""
    path = resolve_path("line", name_or_path)
    shown = _display(path)
    data = read_yaml_file(path, shown)
    if data is None:
        raise ConfigError(f"{shown}: file is empty")
    return validate_line(data, shown, catenary)


def validate_line(data: Any, shown: str, catenary: dict | None = None) -> dict:
    """Schema and cross-key rules of a line config (a dict from a file or Python)."""
    if not isinstance(data, dict):
        raise ConfigError(f"{shown}: a line config must be a mapping, got {type(data).__name__}")
    data = {k: v for k, v in data.items() if k not in ("_source", "_catenary")}
    cfg = check_section(data, LINE_SCHEMA, f"{shown}:")
    cfg["tolerances"] = cfg["tolerances"] or {k: None for k in LINE_SCHEMA["tolerances"].spec}
    _check_rules(cfg, shown)
    if catenary is None:
        try:
            catenary = load_config("catenary", cfg["catenary"])
        except ConfigError as exc:
            raise _err(shown, "catenary", str(exc)) from None
    _check_with_catenary(cfg, catenary, shown)
    cfg["_catenary"] = catenary
    cfg["_source"] = shown
    return cfg


def _err(shown: str, key: str, text: str) -> ConfigError:
    return ConfigError(f"{shown}: {key}: {text}")


def _check_rules(cfg: dict, shown: str) -> None:
    sec, sp, dr, st, ps, ov, tol = (cfg[k] for k in ("sections", "spans", "droppers", "stitch", "presag",
                                                      "overlaps", "tolerances"))
    lo, hi = sp["design_range_m"]
    if lo > hi:
        raise _err(shown, "spans.design_range_m", f"lower end {lo:g} m exceeds upper end {hi:g} m")
    if sp["distribution"] == "discrete":
        for key in ("values_m", "probabilities"):
            if sp[key] is None:
                raise _err(shown, f"spans.{key}", "missing key (needed by distribution: discrete)")
        if sp["grid_m"] is not None:
            raise _err(shown, "spans.grid_m", "only for distribution: uniform_grid")
        if len(sp["values_m"]) != len(sp["probabilities"]):
            raise _err(shown, "spans.probabilities", f"needs {len(sp['values_m'])} entries (one per values_m), "
                       f"got {len(sp['probabilities'])}")
        if abs(sum(sp["probabilities"]) - 1.0) > 1e-9:
            raise _err(shown, "spans.probabilities", f"must sum to 1, got {sum(sp['probabilities']):g}")
        for i, v in enumerate(sp["values_m"]):
            if not lo <= v <= hi:
                raise _err(shown, f"spans.values_m[{i}]", f"{v:g} m lies outside spans.design_range_m "
                           f"[{lo:g}, {hi:g}] m")
    else:
        if sp["grid_m"] is None:
            raise _err(shown, "spans.grid_m", "missing key (needed by distribution: uniform_grid)")
        for key in ("values_m", "probabilities"):
            if sp[key] is not None:
                raise _err(shown, f"spans.{key}", "only for distribution: discrete")
    values = _span_values(sp)
    smax = float(values.max())
    n_ov_max = max(ov["spans"])
    min_spans = 2 * n_ov_max + 1
    if (sec["length_m"] is None) == (sec["spans"] is None):
        raise _err(shown, "sections", "give exactly one of length_m and spans")
    if sec["length_m"] is not None:
        a, b = sec["length_m"]
        if b - a < smax:
            raise _err(shown, "sections.length_m", f"range [{a:g}, {b:g}] m must be at least one span "
                       f"({smax:g} m) wide")
        if a < min_spans * smax:
            raise _err(shown, "sections.length_m", f"minimum {a:g} m is too short for {min_spans} spans of "
                       f"up to {smax:g} m (two overlaps of up to {n_ov_max} spans and one span between)")
    elif sec["spans"] < min_spans:
        raise _err(shown, "sections.spans", f"needs at least {min_spans} spans (two overlaps of up to "
                   f"{n_ov_max} spans and one span between), got {sec['spans']}")
    if dr["layout"] == "rules":
        for key in ("first_dropper_m", "between"):
            if dr[key] is None:
                raise _err(shown, f"droppers.{key}", "missing key (needed by layout: rules)")
        ups = [r["up_to_span_m"] for r in dr["between"]]
        if any(b <= a for a, b in zip(ups, ups[1:])):
            raise _err(shown, "droppers.between", "up_to_span_m must be strictly increasing")
        if ups[-1] < hi:
            raise _err(shown, "droppers.between", f"the last up_to_span_m ({ups[-1]:g} m) must cover the "
                       f"longest design span ({hi:g} m)")
        if 2 * dr["first_dropper_m"] >= lo:
            raise _err(shown, "droppers.first_dropper_m", f"{dr['first_dropper_m']:g} m from each support "
                       f"leaves no room in a {lo:g} m span")
    else:
        for key in ("first_dropper_m", "between"):
            if dr[key] is not None:
                raise _err(shown, f"droppers.{key}", "only for layout: rules (layout: catenary takes the "
                           "catenary config's droppers.positions_m, scaled with the span)")
        if st is not None:
            raise _err(shown, "stitch", "needs droppers.layout: rules (the catenary layout has no stitch droppers)")
    if st is not None:
        mins = [r["min_span_m"] for r in st["rules"]]
        if any(b <= a for a, b in zip(mins, mins[1:])):
            raise _err(shown, "stitch.rules", "min_span_m must be strictly increasing")
        for i, r in enumerate(st["rules"]):
            if r["dropper_offsets_m"][-1] >= r["length_m"] / 2:
                raise _err(shown, f"stitch.rules[{i}].dropper_offsets_m", f"{r['dropper_offsets_m'][-1]:g} m "
                           f"reaches beyond the stitch wire's end ({r['length_m'] / 2:g} m from the support)")
            if r["length_m"] >= r["min_span_m"]:
                raise _err(shown, f"stitch.rules[{i}].length_m", f"{r['length_m']:g} m is not shorter than "
                           f"the shortest span it is used for ({r['min_span_m']:g} m)")
    if (ps["mm"] is None) == (ps["fraction_of_span"] is None):
        raise _err(shown, "presag", "give exactly one of mm and fraction_of_span")
    if ov["raise_at_anchor_m"] < ov["raise_at_support_m"]:
        raise _err(shown, "overlaps.raise_at_anchor_m", f"{ov['raise_at_anchor_m']:g} m is below "
                   f"raise_at_support_m ({ov['raise_at_support_m']:g} m)")
    hz = tol["contact_wire_height"]
    if hz is not None:
        if hz["model"] == "psd" and hz["correlation_length_m"] is None:
            raise _err(shown, "tolerances.contact_wire_height.correlation_length_m", "missing key (needed by "
                       "model: psd)")
        if hz["model"] == "independent" and hz["correlation_length_m"] is not None:
            raise _err(shown, "tolerances.contact_wire_height.correlation_length_m", "only for model: psd")
    if tol["span_length_m"] is not None:
        minus, plus = tol["span_length_m"]
        if not minus <= 0.0 <= plus:
            raise _err(shown, "tolerances.span_length_m", f"needs [minus <= 0, plus >= 0] m, got "
                       f"[{minus:g}, {plus:g}]")
        if lo + minus <= 0:
            raise _err(shown, "tolerances.span_length_m", f"{minus:g} m would leave a span of {lo + minus:g} m")


def _check_with_catenary(cfg: dict, cat: dict, shown: str) -> None:
    if cfg["stitch"] is not None and not cat.get("stitch_wire"):
        raise _err(shown, "stitch", f"catenary {cat.get('name', cfg['catenary'])!r} has no stitch_wire section "
                   f"(its mass, tension and stiffness)")


def _span_values(sp: dict) -> np.ndarray:
    if sp["distribution"] == "discrete":
        return np.array(sp["values_m"], dtype=float)
    lo, hi = sp["design_range_m"]
    n = int(math.floor((hi - lo) / sp["grid_m"] + 1e-9))
    return lo + sp["grid_m"] * np.arange(n + 1)


def _span_probabilities(sp: dict, values: np.ndarray) -> np.ndarray:
    if sp["distribution"] == "discrete":
        return np.array(sp["probabilities"], dtype=float)
    return np.full(len(values), 1.0 / len(values))


# ----------------------------------------------------------------------------- the line
@dataclass
class Line:
    """A generated line: tension sections (absolute positions, m), overlaps and deviations."""

    name: str
    seed: int
    requested_length_m: float
    sections: list[CatenaryLayout]
    overlaps: list[tuple[float, float, float]]  # (start_m, end_m, mid_m): first mast, last mast, crossing point
    overlap_spans: list[int]
    masts_m: np.ndarray  # (n_mast,) realised mast positions, m
    design_spans_m: np.ndarray  # (n_mast - 1,) design span lengths, m
    section_masts: list[tuple[int, int]]  # first and last mast index of each section
    deviations: list[dict]  # per section: the realised deviations (see to_json)
    design: list[dict]  # per section: design positions and heights before the tolerances
    config: dict = field(repr=False, default_factory=dict)

    @property
    def length_m(self) -> float:
        return float(self.masts_m[-1] - self.masts_m[0])

    @property
    def spans_m(self) -> np.ndarray:
        return np.diff(self.masts_m)

    @cached_property
    def _overlap_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        ov = np.array([(a, b) for a, b, _ in self.overlaps], dtype=float).reshape(-1, 2)
        return ov[:, 0], ov[:, 1]

    def overlap_place(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Where positions ``x`` (m, any shape) are in the overlaps: ``(inside, progress)``, of
        ``x``'s shape. ``inside`` is True from an overlap's first mast up to (not at) its last,
        ``progress`` the share of that overlap passed there (0 outside one)."""
        x = np.asarray(x, dtype=float)
        start, end = self._overlap_bounds
        if not len(start):
            return np.zeros(x.shape, bool), np.zeros(x.shape)
        k = np.searchsorted(start, x, side="right") - 1  # the last overlap starting at or before x
        kc = np.maximum(k, 0)
        inside = (k >= 0) & (x < end[kc])
        return inside, np.where(inside, (x - start[kc]) / (end[kc] - start[kc]), 0.0)

    def to_json(self) -> dict:
        """The concrete line as plain JSON data (every dropper, stitch and overlap with its deviations)."""
        cfg = self.config
        sections = []
        for k, (sec, dev, des) in enumerate(zip(self.sections, self.deviations, self.design)):
            a, b = self.section_masts[k]
            drops = [{"x_m": float(x), "design_x_m": float(dx0), "dx_m": float(ddx), "height_m": float(h),
                      "design_height_m": float(h0), "dz_m": float(dz), "span": int(s)}
                     for x, dx0, ddx, h, h0, dz, s in zip(sec.droppers_m, des["droppers_m"], dev["dropper_dx_m"],
                                                          sec.dropper_height_m, des["dropper_height_m"],
                                                          dev["dropper_dz_m"], des["dropper_span"])]
            stitches = []
            for j, stt in enumerate(sec.stitches):
                sd = dev["stitches"][j]
                stitches.append({
                    "support": int(stt.support), "support_m": float(sec.supports_m[stt.support]),
                    "start_m": float(stt.start_m), "end_m": float(stt.end_m),
                    "length_m": float(stt.end_m - stt.start_m), "tension_N": float(stt.tension_N),
                    "tension_factor": float(sd["tension_factor"]),
                    "droppers": [{"x_m": float(x), "design_x_m": float(x0), "dx_m": float(ddx),
                                  "height_m": float(h), "design_height_m": float(h0), "dz_m": float(dz)}
                                 for x, x0, ddx, h, h0, dz in zip(stt.droppers_m, sd["design_droppers_m"],
                                                                  sd["dx_m"], stt.dropper_height_m,
                                                                  sd["design_height_m"], sd["dz_m"])]})
            supports = [{"x_m": float(x), "design_x_m": float(x0), "height_m": float(h),
                         "design_height_m": float(h0), "dz_m": float(dz), "steady_arm_scale": float(s)}
                        for x, x0, h, h0, dz, s in zip(sec.supports_m, des["supports_m"], sec.support_height_m,
                                                        des["support_height_m"], dev["support_dz_m"],
                                                        sec.steady_arm_scale)]
            sections.append({
                "index": k, "name": sec.name, "first_mast": int(a), "last_mast": int(b),
                "start_m": sec.start_m, "end_m": sec.end_m, "length_m": sec.end_m - sec.start_m,
                "spans_m": sec.spans_m.tolist(), "design_spans_m": self.design_spans_m[a:b].tolist(),
                "span_deviation_m": (sec.spans_m - self.design_spans_m[a:b]).tolist(),
                "contact_tension_N": float(sec.contact_tension_N),
                "messenger_tension_N": float(sec.messenger_tension_N),
                "contact_tension_factor": float(dev["contact_tension_factor"]),
                "messenger_tension_factor": float(dev["messenger_tension_factor"]),
                "supports": supports, "droppers": drops, "stitches": stitches,
            })
        ov = cfg["overlaps"]
        overlaps = [{"start_m": float(s), "end_m": float(e), "mid_m": float(m), "spans": int(n),
                     "sections": [k, k + 1], "raise_at_support_m": ov["raise_at_support_m"],
                     "raise_at_anchor_m": ov["raise_at_anchor_m"]}
                    for k, ((s, e, m), n) in enumerate(zip(self.overlaps, self.overlap_spans))]
        return {"name": self.name, "config": cfg.get("_source", ""), "catenary": cfg["_catenary"].get("name", ""),
                "seed": self.seed, "requested_length_m": self.requested_length_m, "length_m": self.length_m,
                "masts_m": self.masts_m.tolist(), "design_spans_m": self.design_spans_m.tolist(),
                "presag": dict(cfg["presag"]), "tolerances": _tolerances_json(cfg["tolerances"]),
                "sections": sections, "overlaps": overlaps}

    def summary(self) -> dict:
        """Counts and ranges of the line (what ``cpvt line`` prints)."""
        spans = self.spans_m
        n_drop = sum(len(s.droppers_m) for s in self.sections)
        n_stitch = sum(len(s.stitches) for s in self.sections)
        dx = np.concatenate([d["dropper_dx_m"] for d in self.deviations] + [np.zeros(0)])
        dz = np.concatenate([d["dropper_dz_m"] for d in self.deviations] + [np.zeros(0)])
        heights = np.concatenate([s.dropper_height_m for s in self.sections] + [np.zeros(0)])
        return {
            "name": self.name, "config": self.config.get("_source", ""),
            "catenary": self.config["_catenary"].get("name", ""), "seed": self.seed,
            "requested_length_m": self.requested_length_m, "length_m": self.length_m,
            "sections": len(self.sections), "masts": len(self.masts_m), "spans": len(spans),
            "overlaps": len(self.overlaps),
            "section_lengths_m": [s.end_m - s.start_m for s in self.sections],
            "span_m": {"min": float(spans.min()), "max": float(spans.max()), "mean": float(spans.mean())},
            "droppers": int(n_drop), "stitches": int(n_stitch),
            "dropper_height_m": {"min": float(heights.min()), "max": float(heights.max())} if len(heights) else None,
            "deviations": {"span_rms_m": float(np.sqrt(np.mean((spans - self.design_spans_m) ** 2))),
                           "dropper_dx_rms_m": float(np.sqrt(np.mean(dx ** 2))) if len(dx) else 0.0,
                           "dropper_dz_rms_m": float(np.sqrt(np.mean(dz ** 2))) if len(dz) else 0.0},
            "tolerances": _tolerances_json(self.config["tolerances"]),
        }

    def section_at(self, x: float) -> list[int]:
        """Indices of the sections whose span range holds ``x`` (two inside an overlap)."""
        return [k for k, s in enumerate(self.sections) if s.start_m <= x <= s.end_m]


def _tolerances_json(tol: dict) -> dict:
    return {k: (dict(v) if isinstance(v, dict) else v) for k, v in tol.items()}


def _rng(seed: int, kind: str, *sub: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_STREAM[kind], *sub)))


class _SpanDrawer:
    """Design span lengths one after the other: repeat the previous span with
    ``repeat_probability``, else draw from the distribution restricted to the values the
    neighbour rule allows next to the previous span (probabilities renormalised)."""

    def __init__(self, sp: dict, rng: np.random.Generator, shown: str):
        self.sp, self.rng, self.shown = sp, rng, shown
        self.values = _span_values(sp)
        self.p = _span_probabilities(sp, self.values)
        self.prev: float | None = None

    def __call__(self) -> float:
        sp, rng = self.sp, self.rng
        u = rng.random()  # always drawn: the stream's position does not depend on the branch
        if self.prev is not None and u < sp["repeat_probability"]:
            return self.prev
        p = self.p.copy()
        ratio = sp["max_neighbour_ratio"]
        if self.prev is not None and ratio is not None:
            ok = np.maximum(self.values, self.prev) <= ratio * np.minimum(self.values, self.prev) * (1 + 1e-12)
            p = np.where(ok, p, 0.0)
        if p.sum() <= 0.0:
            raise _err(self.shown, "spans.max_neighbour_ratio", f"no design span may follow {self.prev:g} m")
        s = float(self.values[rng.choice(len(self.values), p=p / p.sum())])
        self.prev = s
        return s


def generate_line(cfg: dict | str | os.PathLike, seed: int, length_m: float | None = None) -> Line:
    """A concrete line from a line config (a validated dict, or a NAME or PATH), a seed
    (int >= 0) and a length (m, 600..60000; default the config's ``length_m``).

    The line ends with a complete section: the last section is cut at the first mast at or
    beyond the requested length (realised positions), but keeps at least ``2 n + 1`` spans
    (``n`` the longest overlap) so that it is a proper tension section; the line can
    therefore be longer than asked. Same arguments give a bit-identical line."""
    if not isinstance(cfg, dict):
        cfg = load_line(cfg)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be a whole number >= 0, got {seed!r}")
    seed = int(seed)
    want = float(cfg["length_m"] if length_m is None else length_m)
    if not math.isfinite(want) or not LENGTH_RANGE_M[0] - 1e-6 <= want <= LENGTH_RANGE_M[1] + 1e-6:
        raise InputError(f"line length must be {LENGTH_RANGE_M[0]:g}..{LENGTH_RANGE_M[1]:g} m, got {want:g} m")
    shown = cfg.get("_source", cfg.get("name", "line"))
    tol = cfg["tolerances"]
    sec_cfg, ov_cfg = cfg["sections"], cfg["overlaps"]

    # ---- masts and sections (design stream; the span tolerance from its own stream, one draw per span)
    rng_d = _rng(seed, "design")
    rng_s = _rng(seed, "span_length")
    draw = _SpanDrawer(cfg["spans"], rng_d, shown)
    smax = float(draw.values.max())
    design: list[float] = []
    real: list[float] = []

    def add_span():
        s = draw()
        design.append(s)
        dev = rng_s.uniform(*tol["span_length_m"]) if tol["span_length_m"] is not None else 0.0
        real.append(s + dev)

    min_spans = 2 * max(ov_cfg["spans"]) + 1
    section_masts: list[tuple[int, int]] = []
    ov_spans: list[int] = []
    a = 0
    real_end = 0.0  # realised position of mast len(design)
    while True:
        if sec_cfg["spans"] is not None:
            n_target, target = sec_cfg["spans"], None
        else:
            lo, hi = sec_cfg["length_m"]
            n_target, target = None, rng_d.uniform(lo, hi - smax)
        b, design_len, finished = a, 0.0, False
        while True:
            if b >= len(design):
                add_span()
                real_end += real[-1]
            design_len += design[b]
            b += 1
            pos_b = real_end - sum(real[b:])  # realised position of mast b
            if b - a >= min_spans and pos_b >= want - 1e-9:
                finished = True
                break
            if (n_target is not None and b - a >= n_target) or (target is not None and design_len >= target):
                break
        section_masts.append((a, b))
        if finished:
            break
        n_ov = int(ov_cfg["spans"][rng_d.choice(len(ov_cfg["spans"]))])
        ov_spans.append(n_ov)
        a = b - n_ov
    n_span = section_masts[-1][1]
    design_arr = np.array(design[:n_span])
    masts = np.concatenate([[0.0], np.cumsum(real[:n_span])])
    design_masts = np.concatenate([[0.0], np.cumsum(design_arr)])

    # ---- overlaps: (first mast, last mast, crossing point)
    overlaps, crossing = [], []
    for k, n_ov in enumerate(ov_spans):
        m0, mn = section_masts[k + 1][0], section_masts[k][1]
        if n_ov % 2:
            j = m0 + n_ov // 2
            mid = 0.5 * (masts[j] + masts[j + 1])
        else:
            mid = float(masts[m0 + n_ov // 2])
        overlaps.append((float(masts[m0]), float(masts[mn]), float(mid)))
        crossing.append(mid)

    cat = cfg["_catenary"]
    params = {k: copy.deepcopy(cat[k]) for k in ("contact_wire", "messenger_wire", "stitch_wire", "droppers",
                                                 "steady_arm", "messenger_support", "damping", "encumbrance_m")
              if cat.get(k) is not None}
    sections, deviations, designs = [], [], []
    for k, (a, b) in enumerate(section_masts):
        lay, dev, des = _build_section(cfg, params, seed, k, masts[a:b + 1], design_arr[a:b],
                                       design_masts[a:b + 1],
                                       incoming=(crossing[k - 1] if k > 0 else None),
                                       outgoing=(crossing[k] if k < len(crossing) else None),
                                       shown=shown)
        sections.append(lay)
        deviations.append(dev)
        designs.append(des)
    line = Line(name=cfg["name"], seed=seed, requested_length_m=want, sections=sections, overlaps=overlaps,
                overlap_spans=ov_spans, masts_m=masts, design_spans_m=design_arr, section_masts=section_masts,
                deviations=deviations, design=designs, config=cfg)
    check_line(line)
    return line


def _raise_profile(x: np.ndarray, sup: np.ndarray, incoming, outgoing, ov: dict) -> np.ndarray:
    """Overlap rise of this section's contact wire at ``x`` (m): zero in running; from the
    crossing point a parabola with zero slope there (no kink a dropper would have to push
    down) up to ``raise_at_support_m`` at the first mast past the crossing, then linear (by
    position) to ``raise_at_anchor_m`` at the anchor."""
    x = np.asarray(x, dtype=float)
    r = np.zeros_like(x)
    rs, ra = ov["raise_at_support_m"], ov["raise_at_anchor_m"]

    def rise(d, sup_d):  # d: distance past the crossing; sup_d: distances of the masts past it
        first, anchor = sup_d[0], sup_d[-1]
        out = np.where(d <= first, rs * (np.clip(d, 0.0, None) / first) ** 2, 0.0)
        if anchor > first:
            out = np.where(d > first, rs + (ra - rs) * (d - first) / (anchor - first), out)
        return out
    if outgoing is not None:
        sup_d = sup[sup > outgoing + 1e-9] - outgoing
        r += np.where(x > outgoing, rise(x - outgoing, sup_d), 0.0)
    if incoming is not None:
        sup_d = (incoming - sup[sup < incoming - 1e-9])[::-1]
        r += np.where(x < incoming, rise(incoming - x, sup_d), 0.0)
    return r


def _between_count(dr: dict, span: float) -> int:
    for rule in dr["between"]:
        if span <= rule["up_to_span_m"] + 1e-9:
            return int(rule["count"])
    return int(dr["between"][-1]["count"])


def _stitch_rule(st: dict | None, span_left: float, span_right: float):
    """The stitch rule for a support between two design spans (by the shorter one), or None."""
    if st is None:
        return None, None
    s = min(span_left, span_right)
    best = None
    for i, rule in enumerate(st["rules"]):
        if s >= rule["min_span_m"] - 1e-9:
            best = i
    return (None, None) if best is None else (best, st["rules"][best])


def _correlated_profile(rng: np.random.Generator, sigma: float, ell: float, x0: float, x1: float):
    """A stationary zero-mean Gaussian random profile on ``[x0, x1]`` (m) with the covariance
    ``sigma**2 * exp(-r**2 / (2 ell**2))``, i.e. the one-sided PSD in wavenumber ``k`` (rad/m)
    ``G(k) = sigma**2 * ell * sqrt(2/pi) * exp(-(k ell)**2 / 2)`` (``int_0^inf G dk = sigma**2``).

    Made on the absolute grid ``n * PROFILE_STEP_M`` as white noise (one standard normal per grid
    node, drawn in order from the first node the section needs) convolved with the kernel
    ``exp(-r**2 / ell**2)`` (cut at ``|r| = 4 ell``) scaled to variance ``sigma**2`` at the nodes; the
    grid lags then have the covariance above to within the cut (``exp(-8)``) and the grid. Returns a
    function of ``x`` (linear interpolation between the nodes; at 0.5 m against ``ell`` of tens of
    metres that loses under 0.1 % of the variance). The profile at a given ``x`` does not depend on
    ``x1``: a section that ends at another mast keeps the profile where the two overlap."""
    h = PROFILE_STEP_M
    half = int(math.ceil(4.0 * ell / h))
    g = np.exp(-((np.arange(-half, half + 1) * h) / ell) ** 2)
    g *= sigma / math.sqrt(float(np.sum(g * g)))
    n0, n1 = int(math.floor(x0 / h)), int(math.ceil(x1 / h))
    w = rng.standard_normal(n1 - n0 + 1 + 2 * half)
    nodes = np.arange(n0, n1 + 1) * h
    vals = np.convolve(w, g, mode="valid")
    return lambda x: np.interp(np.asarray(x, dtype=float), nodes, vals)


def _build_section(cfg, params, seed, k, X, D, XD, incoming, outgoing, shown):
    """One tension section: masts ``X`` (realised, m), design spans ``D``; returns
    (CatenaryLayout, deviations, design)."""
    tol, dr, st, ps, ov = (cfg[key] for key in ("tolerances", "droppers", "stitch", "presag", "overlaps"))
    cat = cfg["_catenary"]
    n_sp = len(D)
    L = np.diff(X)
    # stitch wires at the interior supports (type by the shorter adjacent design span)
    stitch_at = {}
    for i in range(1, n_sp):
        idx, rule = _stitch_rule(st, D[i - 1], D[i])
        if rule is not None:
            stitch_at[i] = (idx, rule)
    drops, drop_span, sdrops = [], [], {}
    for s in range(n_sp):
        x0, x1 = X[s], X[s + 1]
        if dr["layout"] == "catenary":
            local = np.array(cat["droppers"]["positions_m"], dtype=float)
            pos = x0 + local * (L[s] / cat["spans"]["length_m"])
            drops.extend(pos.tolist())
            drop_span.extend([s] * len(pos))
            continue
        left = x0 + (stitch_at[s][1]["dropper_offsets_m"][-1] if s in stitch_at else dr["first_dropper_m"])
        right = x1 - (stitch_at[s + 1][1]["dropper_offsets_m"][-1] if s + 1 in stitch_at else dr["first_dropper_m"])
        c = _between_count(dr, D[s])
        inner = np.linspace(left, right, c + 2)[1:-1]
        pos = ([] if s in stitch_at else [left]) + inner.tolist() + ([] if s + 1 in stitch_at else [right])
        drops.extend(pos)
        drop_span.extend([s] * len(pos))
    drops = np.array(drops, dtype=float)
    drop_span = np.array(drop_span, dtype=int)
    for i, (idx, rule) in stitch_at.items():
        off = np.array(rule["dropper_offsets_m"], dtype=float)
        sdrops[i] = np.concatenate([X[i] - off[::-1], X[i] + off])

    # design heights: overlap rise + presag
    def presag(x, s, ends):
        p = ps["mm"] * 1e-3 if ps["mm"] is not None else ps["fraction_of_span"] * L[s]
        if ps["definition"] == "parabola":
            a, b = X[s], X[s + 1]
        else:
            a, b = ends[s]
        xi = (x - a) / (b - a)
        return -p * 4.0 * xi * (1.0 - xi)

    ends = {}  # first and last dropper of each span (stitch droppers included), for presag "droppers"
    for s in range(n_sp):
        pts = list(drops[drop_span == s])
        if s in sdrops:
            pts += list(sdrops[s][sdrops[s] > X[s]])
        if s + 1 in sdrops:
            pts += list(sdrops[s + 1][sdrops[s + 1] < X[s + 1]])
        ends[s] = (min(pts), max(pts)) if pts else (X[s], X[s + 1])
    h_drop = _raise_profile(drops, X, incoming, outgoing, ov) + np.array(
        [presag(x, s, ends) for x, s in zip(drops, drop_span)], dtype=float).reshape(-1)
    h_sup = _raise_profile(X, X, incoming, outgoing, ov)
    h_sdrop = {}
    for i, pos in sdrops.items():
        spans_of = np.where(pos < X[i], i - 1, i)
        h_sdrop[i] = _raise_profile(pos, X, incoming, outgoing, ov) + np.array(
            [presag(x, s, ends) for x, s in zip(pos, spans_of)])

    # ---- tolerances (each from its own stream, per section)
    n_d, sup_idx = len(drops), sorted(sdrops)
    n_sd = sum(len(sdrops[i]) for i in sup_idx)
    sig = tol["dropper_position_sigma_m"]
    dx = _rng(seed, "dropper_position", k, 0).normal(0.0, sig, n_d) if sig else np.zeros(n_d)
    sdx = _rng(seed, "dropper_position", k, 1).normal(0.0, sig, n_sd) if sig else np.zeros(n_sd)
    hz = tol["contact_wire_height"]

    def clip(e):
        return np.clip(e, -hz["limit_m"], hz["limit_m"]) if hz["limit_m"] is not None else e

    def height_err(sub, n):
        if not hz or not hz["sigma_m"]:
            return np.zeros(n)
        return clip(_rng(seed, "contact_wire_height", k, sub).normal(0.0, hz["sigma_m"], n))
    sup_dz = np.zeros(n_sp + 1)
    if hz and hz["sigma_m"] and hz["model"] == "psd":
        # one profile per section (its own wire) from sub-stream 3, sampled at the realised positions of
        # every support (the anchors included) and dropper
        xs_stitch = np.concatenate([sdrops[i] + sdx[j:j + len(sdrops[i])] for i, j in
                                    zip(sup_idx, np.cumsum([0] + [len(sdrops[i]) for i in sup_idx]))]
                                   + [np.zeros(0)])
        prof = _correlated_profile(_rng(seed, "contact_wire_height", k, 3), hz["sigma_m"],
                                   hz["correlation_length_m"], float(X[0]), float(X[-1]))
        dz, sdz, sup_dz = (clip(prof(v)) for v in (drops + dx, xs_stitch, np.asarray(X, dtype=float)))
    else:
        dz, sdz = height_err(0, n_d), height_err(1, n_sd)
        sup_dz[1:-1] = height_err(2, n_sp - 1)
    tp = tol["tension_pct"]
    tf = 1.0 + _rng(seed, "tension", k, 0).uniform(-tp, tp, 2) / 100.0 if tp else np.ones(2)
    stf = 1.0 + _rng(seed, "tension", k, 1).uniform(-tp, tp, len(sup_idx)) / 100.0 if tp else np.ones(len(sup_idx))
    sa = tol["steady_arm_scale_pct"]
    sa_scale = np.ones(n_sp + 1)
    if sa:
        sa_scale[1:-1] = 1.0 + _rng(seed, "steady_arm", k).uniform(-sa, sa, n_sp - 1) / 100.0

    stitches, stitch_dev, j0 = [], [], 0
    stitch_wire = params.get("stitch_wire") or {}
    for n_st, i in enumerate(sup_idx):
        idx, rule = stitch_at[i]
        m = len(sdrops[i])
        ddx, ddz = sdx[j0:j0 + m], sdz[j0:j0 + m]
        j0 += m
        half = rule["length_m"] / 2
        stitches.append(Stitch(support=i, start_m=float(X[i] - half), end_m=float(X[i] + half),
                               droppers_m=sdrops[i] + ddx, dropper_height_m=h_sdrop[i] + ddz,
                               tension_N=float(stitch_wire.get("tension_N", 0.0) * stf[n_st])))
        stitch_dev.append({"rule": idx, "design_droppers_m": sdrops[i], "dx_m": ddx, "design_height_m": h_sdrop[i],
                           "dz_m": ddz, "tension_factor": float(stf[n_st])})
    lay = CatenaryLayout(
        name=f"{cfg['name']}[{k}]", source=f"{shown} seed {seed} section {k}", params=params,
        supports_m=np.array(X, dtype=float), support_height_m=h_sup + sup_dz, steady_arm_scale=sa_scale,
        droppers_m=drops + dx, dropper_height_m=h_drop + dz,
        contact_tension_N=float(cat["contact_wire"]["tension_N"] * tf[0]),
        messenger_tension_N=float(cat["messenger_wire"]["tension_N"] * tf[1]), stitches=stitches)
    dev = {"span_deviation_m": L - D, "dropper_dx_m": dx, "dropper_dz_m": dz, "support_dz_m": sup_dz,
           "steady_arm_scale": sa_scale, "contact_tension_factor": float(tf[0]),
           "messenger_tension_factor": float(tf[1]), "stitches": stitch_dev}
    des = {"supports_m": np.array(XD, dtype=float), "support_height_m": h_sup, "droppers_m": drops,
           "dropper_height_m": h_drop, "dropper_span": drop_span}
    return lay, dev, des


# ----------------------------------------------------------------------------- result checks
def check_line(line: Line) -> None:
    """Checks of a generated line; one-line ConfigError naming the option at fault."""
    cfg = line.config
    shown = cfg.get("_source", cfg.get("name", "line"))
    tol = cfg["tolerances"]
    lo, hi = cfg["spans"]["design_range_m"]
    for i, s in enumerate(line.design_spans_m):
        if not lo - 1e-9 <= s <= hi + 1e-9:
            raise _err(shown, "spans.design_range_m", f"design span {i} is {s:g} m, outside [{lo:g}, {hi:g}] m")
    minus, plus = tol["span_length_m"] or (0.0, 0.0)
    for i, (s, d) in enumerate(zip(line.spans_m, line.design_spans_m)):
        if not d + minus - 1e-9 <= s <= d + plus + 1e-9:
            raise _err(shown, "tolerances.span_length_m", f"span {i} is {s:g} m against the design {d:g} m")
    pos_key = "tolerances.dropper_position_sigma_m" if tol["dropper_position_sigma_m"] else "droppers"
    sec_len = cfg["sections"]["length_m"]
    for k, sec in enumerate(line.sections):
        X = sec.supports_m
        if sec_len is not None and k < len(line.sections) - 1:
            a, b = line.section_masts[k]
            dlen = float(line.design_spans_m[a:b].sum())
            if not sec_len[0] - 1e-6 <= dlen <= sec_len[1] + 1e-6:
                raise _err(shown, "sections.length_m", f"section {k} has a design length of {dlen:g} m")
        # every dropper (messenger and stitch) strictly inside its span, in order
        pts = [(x, "dropper") for x in sec.droppers_m]
        for stt in sec.stitches:
            pts += [(x, "stitch dropper") for x in stt.droppers_m]
        xs = np.array(sorted(p[0] for p in pts))
        if np.any(np.isin(xs, X)) or np.any(np.diff(xs) <= 0):
            raise _err(shown, pos_key, f"section {k}: two droppers coincide or a dropper sits on a support")
        span_of = np.searchsorted(X, xs) - 1
        if np.any(span_of < 0) or np.any(span_of >= len(X) - 1):
            raise _err(shown, pos_key, f"section {k}: a dropper lies outside the section")
        design = line.design[k]
        ds = design["dropper_span"]
        real_span = np.searchsorted(X, sec.droppers_m) - 1
        if np.any(real_span != ds):
            j = int(np.argmax(real_span != ds))
            raise _err(shown, pos_key, f"section {k}: dropper at {sec.droppers_m[j]:.3f} m left its span {ds[j]}")
        if np.any(np.diff(sec.droppers_m) <= 0):
            raise _err(shown, pos_key, f"section {k}: droppers change order")
        for j, stt in enumerate(sec.stitches):
            i = stt.support
            if stt.start_m <= X[i - 1] or stt.end_m >= X[i + 1]:
                raise _err(shown, "stitch.rules", f"section {k}: the stitch wire at {X[i]:g} m "
                           f"({stt.end_m - stt.start_m:g} m) is longer than its spans allow")
            if np.any(stt.droppers_m <= stt.start_m) or np.any(stt.droppers_m >= stt.end_m):
                raise _err(shown, pos_key, f"section {k}: a stitch dropper at {X[i]:g} m lies beyond its stitch wire")
            if j + 1 < len(sec.stitches) and sec.stitches[j + 1].support == i + 1 \
                    and sec.stitches[j + 1].start_m <= stt.end_m:
                raise _err(shown, "stitch.rules", f"section {k}: the stitch wires at {X[i]:g} m and "
                           f"{X[i + 1]:g} m reach each other")
        for stt in sec.stitches:
            i = stt.support
            if np.any((sec.droppers_m > stt.start_m) & (sec.droppers_m < stt.end_m)):
                raise _err(shown, "droppers.between", f"section {k}: a dropper hangs under the stitch wire "
                           f"at {X[i]:g} m")
    # sections cover the line, neighbours meet at overlaps that share their masts
    if line.sections[0].start_m != 0.0 or line.sections[-1].end_m != line.length_m:
        raise _err(shown, "overlaps.spans", "the sections do not cover the line from 0 to its end")
    if len(line.overlaps) != len(line.sections) - 1:
        raise _err(shown, "overlaps.spans", "one overlap is needed between each pair of neighbouring sections")
    for k, (A, B) in enumerate(zip(line.sections, line.sections[1:])):
        n = line.overlap_spans[k]
        start, end, mid = line.overlaps[k]
        if not (A.start_m < B.start_m < A.end_m < B.end_m) or not start < mid < end:
            raise _err(shown, "overlaps.spans", f"sections {k} and {k + 1} do not overlap")
        if len(A.supports_m) < n + 1 or not np.array_equal(A.supports_m[-(n + 1):], B.supports_m[:n + 1]):
            raise _err(shown, "overlaps.spans", f"sections {k} and {k + 1} do not share the {n + 1} masts "
                       f"of their overlap")
        if B.start_m != start or A.end_m != end:
            raise _err(shown, "overlaps.spans", f"overlap {k} does not run from section {k + 1}'s first "
                       f"anchor to section {k}'s last")


# ----------------------------------------------------------------------------- figure
def _profile(sec: CatenaryLayout) -> tuple[np.ndarray, np.ndarray]:
    xs = [sec.supports_m, sec.droppers_m] + [s.droppers_m for s in sec.stitches]
    hs = [sec.support_height_m, sec.dropper_height_m] + [s.dropper_height_m for s in sec.stitches]
    x, h = np.concatenate(xs), np.concatenate(hs)
    order = np.argsort(x, kind="stable")
    return x[order], h[order]


def plot_line(line: Line, path) -> Path:
    """PNG of the design contact-wire height along the line (each section a colour;
    supports, droppers and overlaps marked), with a zoom on the first overlap."""
    from matplotlib.figure import Figure

    from .io import savefig

    fig = Figure(figsize=(11, 6.5))
    axes = fig.subplots(2, 1)
    if line.overlaps:
        s, e, _ = line.overlaps[0]
        pad = 0.5 * (e - s)
        zoom = (s - pad, e + pad)
    else:
        zoom = (0.0, min(line.length_m, 200.0))
    for ax, xlim in zip(axes, [(0.0, line.length_m), zoom]):
        for k, sec in enumerate(line.sections):
            color = f"C{k % 10}"
            x, h = _profile(sec)
            ax.plot(x, h * 1e3, lw=0.8, color=color, label=f"section {k}" if k < 12 else None)
            ax.plot(sec.supports_m, sec.support_height_m * 1e3, ls="none", marker="|", ms=9, color=color)
            if ax is axes[1]:
                ax.plot(sec.droppers_m, sec.dropper_height_m * 1e3, ls="none", marker=".", ms=3, color=color)
                for st in sec.stitches:
                    ax.plot(st.droppers_m, st.dropper_height_m * 1e3, ls="none", marker="v", ms=3, color=color)
        for (s, e, m) in line.overlaps:
            ax.axvspan(s, e, color="0.85", zorder=0)
            if ax is axes[1]:
                ax.axvline(m, color="0.5", lw=0.6, ls="--")
        ax.set_xlim(*xlim)
        ax.set_ylabel("contact-wire height (mm)")
        ax.grid(alpha=0.3)
    axes[0].set_title(f"{line.name} (seed {line.seed}): {len(line.sections)} sections, {len(line.spans_m)} spans, "
                      f"{line.length_m / 1e3:.3f} km; grey: overlaps")
    axes[0].legend(loc="upper right", fontsize=7, ncol=6)
    axes[1].set_title("first overlap (| supports, . droppers, v stitch droppers, -- crossing point)"
                      if line.overlaps else "first spans (| supports, . droppers, v stitch droppers)")
    axes[1].set_xlabel("position along the line (m)")
    fig.tight_layout()
    savefig(fig, path, dpi=100)
    return Path(path)


# ----------------------------------------------------------------------------- static elasticity


def line_elasticity(line: Line, element_length_m: float, step_m: float = 1.0) -> dict:
    """Static elasticity (mm/N: the contact wire's uplift per newton of upward force) along
    each tension section, from the section's own FE model
    (:func:`~cpvt_env.catenary.build_catenary_layout` meshed at ``element_length_m``) and
    :func:`cpvt_env.elasticity.flexibility` (one banded factorisation of the section's ``K``
    and the band of its inverse by selected inversion). Positions every ``step_m`` (about; evenly
    spaced) from the section's second support to its last but one: the first and the last
    span (at the anchors) are skipped.

    The planar model has no mechanical coupling between sections: in an overlap both
    sections' contact wires exist side by side, each hanging from its own messenger, and
    each section's values here are those of its own wire alone. Where a pantograph touches
    both wires (around the crossing point) it meets two springs in parallel, with the
    contact force shared by how far each wire is pushed up; that combined elasticity
    is not a single number of either section and is not reported. ``in_running`` restricts
    a section's values to where its wire is the running one (between the crossing points
    of its overlaps, within the evaluated range).

    Returns ``{"min_mm_per_N", "max_mm_per_N", "nonuniformity_pct", "per_section": [...],
    "profiles": [...]}``: min and max over every evaluated position of every section,
    non-uniformity ``(max - min) / (max + min)`` in % (EN 50119's measure); per section its
    evaluated range, points, min, max, mean, non-uniformity and ``in_running``; profiles
    the positions (m) and values (mm/N) per section (for the figure)."""
    from .catenary import build_catenary_layout
    from .elasticity import flexibility

    if not (isinstance(step_m, (int, float)) and math.isfinite(step_m) and step_m > 0):
        raise InputError(f"step_m must be a positive number, got {step_m!r}")
    crossings = [m for (_, _, m) in line.overlaps]

    def stats(e):
        lo, hi = float(e.min()), float(e.max())
        return {"min_mm_per_N": lo, "max_mm_per_N": hi, "mean_mm_per_N": float(e.mean()),
                "nonuniformity_pct": 100.0 * (hi - lo) / (hi + lo)}

    per, profiles = [], []
    for k, sec in enumerate(line.sections):
        X = sec.supports_m
        a, b = (float(X[1]), float(X[-2])) if len(X) > 3 else (float(X[0]), float(X[-1]))
        xs = np.linspace(a, b, max(int(math.ceil((b - a) / step_m - 1e-9)), 2) + 1)
        cat = build_catenary_layout(sec, element_length_m)
        e = flexibility(cat, xs) * 1e3  # mm/N
        r0 = crossings[k - 1] if k > 0 else -np.inf
        r1 = crossings[k] if k < len(crossings) else np.inf
        run = (xs >= r0) & (xs <= r1)
        entry = {"index": k, "name": sec.name, "start_m": a, "end_m": b, "points": int(len(xs)), **stats(e),
                 "in_running": ({"start_m": float(xs[run][0]), "end_m": float(xs[run][-1]), **stats(e[run])}
                                if run.any() else None)}
        per.append(entry)
        profiles.append({"index": k, "x_m": xs.tolist(), "elasticity_mm_per_N": e.tolist()})
    lo = min(p["min_mm_per_N"] for p in per)
    hi = max(p["max_mm_per_N"] for p in per)
    return {"min_mm_per_N": lo, "max_mm_per_N": hi, "nonuniformity_pct": 100.0 * (hi - lo) / (hi + lo),
            "element_length_m": float(element_length_m), "step_m": float(step_m), "per_section": per,
            "profiles": profiles}


def plot_line_elasticity(line: Line, res: dict, path) -> Path:
    """PNG of the static elasticity along the line (each section a colour, overlaps grey)."""
    from matplotlib.figure import Figure

    from .io import savefig

    fig = Figure(figsize=(11, 3.8))
    ax = fig.subplots()
    for prof in res["profiles"]:
        k = prof["index"]
        ax.plot(prof["x_m"], prof["elasticity_mm_per_N"], lw=0.8, color=f"C{k % 10}",
                label=f"section {k}" if k < 12 else None)
    for (s, e, m) in line.overlaps:
        ax.axvspan(s, e, color="0.85", zorder=0)
        ax.axvline(m, color="0.5", lw=0.6, ls="--")
    ax.set_xlim(0.0, line.length_m)
    ax.set_xlabel("position along the line (m)")
    ax.set_ylabel("static elasticity (mm/N)")
    ax.set_title(f"{line.name} (seed {line.seed}): elasticity {res['min_mm_per_N']:.3f}..{res['max_mm_per_N']:.3f} "
                 f"mm/N, non-uniformity {res['nonuniformity_pct']:.1f} % (anchor spans skipped; grey: overlaps, "
                 f"each section's own wire)", fontsize=9)
    ax.legend(loc="upper right", fontsize=7, ncol=6)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    savefig(fig, path, dpi=100)
    return Path(path)
