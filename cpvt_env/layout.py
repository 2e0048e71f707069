"""The concrete layout of one catenary (one tension section, or the classic
10-span reference case): where its supports, droppers and stitch wires are, and
the heights and tensions it was built to. It is what the line generator
(:mod:`cpvt_env.line`) produces per tension section and what the FE builder
(:func:`cpvt_env.catenary.build_catenary_layout`) consumes.

Coordinates are absolute positions along the line (m). Heights are design
contact-wire heights relative to the nominal working height (m, positive up);
a realised installation error is already included in them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Stitch:
    """A stitch (Y) wire at one support: clamped to the messenger at ``start_m`` and
    ``end_m`` (either side of the support), carrying the stitch droppers to the contact wire."""

    support: int  # index into CatenaryLayout.supports_m
    start_m: float  # m, clamp on the messenger before the support
    end_m: float  # m, clamp on the messenger after the support
    droppers_m: np.ndarray  # (k,) m, stitch-dropper positions (stitch wire -> contact wire)
    dropper_height_m: np.ndarray  # (k,) m, design contact-wire height at each stitch dropper
    tension_N: float  # N, stitch-wire tension (with its realised error)


@dataclass
class CatenaryLayout:
    """One anchored catenary: both wires pinned at the first and the last support.

    ``params`` holds the physical parameters in the catenary-config form
    (``contact_wire``, ``messenger_wire``, optional ``stitch_wire``, ``droppers``,
    ``steady_arm``, ``messenger_support``, ``damping``, ``encumbrance_m``); the
    realised tensions are ``contact_tension_N`` and ``messenger_tension_N``.
    """

    name: str
    source: str  # where it came from (config path, line seed), for error messages
    params: dict
    supports_m: np.ndarray  # (n_sup,) m, increasing; first and last are the anchors
    support_height_m: np.ndarray  # (n_sup,) m, design contact-wire height at each support
    steady_arm_scale: np.ndarray  # (n_sup,) -, factor on the steady-arm stiffness (1 = nominal)
    droppers_m: np.ndarray  # (n_drop,) m, messenger-dropper positions, increasing, strictly inside spans
    dropper_height_m: np.ndarray  # (n_drop,) m, design contact-wire height at each dropper
    contact_tension_N: float
    messenger_tension_N: float
    stitches: list[Stitch] = field(default_factory=list)

    @property
    def start_m(self) -> float:
        return float(self.supports_m[0])

    @property
    def end_m(self) -> float:
        return float(self.supports_m[-1])

    @property
    def spans_m(self) -> np.ndarray:
        return np.diff(self.supports_m)
