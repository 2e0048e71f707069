"""The observation layout of the active-pantograph envs: index, name, scale and unit of
every element, in one place. The env builds its observation from it and the agents
decode observations with it; no index or scale is written anywhere else.

Every element is ``(physical value - offset) / scale``; :meth:`ObservationLayout.decode`
returns the physical value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ObsElement:
    """One observation element: ``obs[index] = value / scale`` (``unit`` of the value)."""

    index: int
    name: str
    scale: float
    unit: str
    doc: str


# the fixed part of the layout (indices 0..8), the same for every option set
FORCE_ERROR = ObsElement(0, "force_error", 100.0, "N", "measured contact force minus the target force")
HEAD_DISP = ObsElement(1, "head_disp", 0.05, "m", "head displacement from its reference (the static start, or the run-in mean: displacement_reference)")
HEAD_VEL = ObsElement(2, "head_vel", 0.5, "m/s", "head velocity")
FRAME_DISP = ObsElement(3, "frame_disp", 0.05, "m", "frame (bottom stage) displacement from the same reference as the head's")
FRAME_VEL = ObsElement(4, "frame_vel", 0.5, "m/s", "frame velocity")
ACTUATOR_FORCE = ObsElement(5, "actuator_force", float("nan"), "N", "actuator force after lag (scale: max_force_N)")
SPEED = ObsElement(6, "speed", 400.0, "km/h", "train speed")
PHASE_SIN = ObsElement(7, "phase_sin", 1.0, "-", "sin of 2 pi (measured position in the span) / span length")
PHASE_COS = ObsElement(8, "phase_cos", 1.0, "-", "cos of the same phase")
SPAN_SCALE_M = 60.0  # m; scale of the optional span_length element (a typical high-speed span)
FIXED = (FORCE_ERROR, HEAD_DISP, HEAD_VEL, FRAME_DISP, FRAME_VEL, ACTUATOR_FORCE, SPEED, PHASE_SIN, PHASE_COS)


class ObservationLayout:
    """The layout of one env: the fixed elements, then ``preview_i`` (static elasticity at
    each preview distance, relative to its span mean), ``section_progress``,
    ``wave_speed_ratio`` and ``span_length`` (the line env's line database), then
    ``in_overlap`` and ``overlap_progress`` (``overlap_position``), when enabled.

    Parameters: ``max_force_N`` (the actuator element's scale), ``n_preview``,
    ``section_progress``, ``span_length``, ``wave_speed_ratio``, ``overlap_position``.
    """

    def __init__(self, max_force_N: float, n_preview: int = 0, section_progress: bool = False,
                 span_length: bool = False, wave_speed_ratio: bool = False, overlap_position: bool = False):
        els = [e if e is not ACTUATOR_FORCE else ObsElement(5, e.name, float(max_force_N), e.unit, e.doc)
               for e in FIXED]
        for i in range(n_preview):
            els.append(ObsElement(len(els), f"preview_{i}", 1.0, "-",
                                  "static elasticity at the preview distance minus its span mean, / mean "
                                  "(preview_scale='line_rms': also / its rms along the line)"))
        if section_progress:
            els.append(ObsElement(len(els), "section_progress", 1.0, "-", "share of the controlled section done"))
        if wave_speed_ratio:
            els.append(ObsElement(len(els), "wave_speed_ratio", 1.0, "-",
                                  "train speed over the design wave speed sqrt(T / m) of the contact wire (line "
                                  "database: its tension and type)"))
        if span_length:
            els.append(ObsElement(len(els), "span_length", SPAN_SCALE_M, "m",
                                  "length of the span the measured position is in (line database: the surveyed mast spacing)"))
        if overlap_position:
            els.append(ObsElement(len(els), "in_overlap", 1.0, "-",
                                  "1 when the measured position is in an overlap (line database: from its first to "
                                  "its last mast), else 0"))
            els.append(ObsElement(len(els), "overlap_progress", 1.0, "-",
                                  "share of that overlap passed, from 0 at its first mast to just below 1 before its last "
                                  "(0 outside one)"))
        self.elements = tuple(els)
        self._by_name = {e.name: e for e in els}
        self.scales = np.array([e.scale for e in els])

    def __len__(self) -> int:
        return len(self.elements)

    def __getitem__(self, name: str) -> ObsElement:
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"no observation element {name!r}; the layout has {', '.join(self._by_name)}") from None

    def index(self, name: str) -> int:
        return self[name].index

    def decode(self, obs, name: str) -> float:
        """Physical value (in the element's unit) of ``name`` in ``obs``."""
        e = self[name]
        return float(obs[e.index]) * e.scale

    def table(self) -> str:
        """Markdown table of the layout."""
        rows = ["| index | element | scale | unit |", "|---:|---|---:|---|"]
        rows += [f"| {e.index} | {e.name}: {e.doc} | {e.scale:g} | {e.unit} |" for e in self.elements]
        return "\n".join(rows)


def decode(obs, element: ObsElement) -> float:
    """Physical value of a fixed element (not the actuator force, whose scale is per env)."""
    return float(obs[element.index]) * element.scale
