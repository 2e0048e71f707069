"""Generic finite-element mesh and assembly over element DOF maps.

A structure is a set of tensioned Euler–Bernoulli beams (:class:`BeamWire`) on one
grid of nodes along ``x``: each beam uses a run of consecutive grid nodes and
gives, for each of them, the global DOFs of its ``w`` and ``theta``
(``BeamWire.dofs``, shape ``(n, 2)``). Two beams may share a DOF (a pin joint:
the same ``w`` DOF, each its own ``theta``). The element DOF map of element
``e`` of a beam is ``[w_e, theta_e, w_e+1, theta_e+1]`` (:meth:`BeamWire.element_dofs`);
element matrices (:mod:`cpvt_env.fem`) are scattered through it as COO
triplets, summed when converted to CSR.

The order of the triplets (beam by beam in the order given, element by element
along ``x``, the 16 entries of an element row-major) is part of the contract:
sparse summation of duplicates is order-dependent in the last bit, and the
classic catenary's matrices are reproduced bit for bit only in this order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .fem import beam_mass, beam_stiffness, beam_uniform_load


@dataclass
class BeamWire:
    """One tensioned beam on the grid: nodes ``first .. first + len(dofs) - 1``."""

    name: str
    first: int  # first grid node it uses
    dofs: np.ndarray  # (n, 2) int: global w, theta DOF at each of its nodes
    mass_per_length: float  # kg/m
    bending_stiffness: float  # N·m²
    tension: float  # N

    @property
    def nodes(self) -> np.ndarray:
        return np.arange(self.first, self.first + len(self.dofs))

    def element_dofs(self) -> np.ndarray:
        """(n_el, 4) element DOF maps ``[w_e, theta_e, w_e+1, theta_e+1]``."""
        return np.concatenate([self.dofs[:-1], self.dofs[1:]], axis=1)


def grid(breaks: np.ndarray, element_length: float) -> np.ndarray:
    """Node positions (m): the sorted ``breaks`` with every interval split into equal
    elements no longer than ``element_length``."""
    xs = [breaks[:1]]
    for a, b in zip(breaks[:-1], breaks[1:]):
        n = max(1, math.ceil((b - a) / element_length - 1e-9))
        xs.append(a + (b - a) * np.arange(1, n + 1) / n)
    return np.concatenate(xs)


def merge_breaks(points: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Sorted distinct break points; a point closer than ``tol`` (m) to the one kept
    before it is dropped (coincident supports, droppers and clamps share one node)."""
    p = np.unique(np.asarray(points, dtype=float))
    out = list(p[:1])
    for v in p[1:]:
        if v - out[-1] > tol:
            out.append(v)
    return np.array(out)


def nodes_of(x: np.ndarray, points) -> np.ndarray:
    """Nearest grid node (int64) of each position in ``points``."""
    return np.array([int(np.argmin(np.abs(x - p))) for p in np.atleast_1d(points)], dtype=np.int64)


def _element_matrices(wire: BeamWire, h_all: np.ndarray):
    """Per-element (K, M) of ``wire``; identical lengths share one computation (same values)."""
    cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
    out = []
    for h in h_all:
        key = float(h)
        km = cache.get(key)
        if km is None:
            km = (beam_stiffness(h, wire.bending_stiffness, wire.tension), beam_mass(h, wire.mass_per_length))
            cache[key] = km
        out.append(km)
    return out


def assemble_beams(x: np.ndarray, wires: list[BeamWire]):
    """COO triplets ``(rows, cols, k_values, m_values)`` of the beams' stiffness and mass:
    element after element, wire after wire, each element's 4 x 4 entries row by row."""
    rows, cols, kv, mv = [], [], [], []
    for wire in wires:
        n = len(wire.dofs)
        h_all = np.diff(x[wire.first:wire.first + n])
        E = wire.element_dofs()  # (n_el, 4)
        km = _element_matrices(wire, h_all)
        rows.append(np.repeat(E, 4, axis=1).ravel())
        cols.append(np.tile(E, (1, 4)).ravel())
        kv.append(np.array([k for k, _ in km]).ravel())
        mv.append(np.array([m for _, m in km]).ravel())
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(kv), np.concatenate(mv)


def beam_gravity(x: np.ndarray, wires: list[BeamWire], n_dof: int, g: float) -> np.ndarray:
    """Consistent nodal loads (n_dof,) of the beams' own weight (N, positive up)."""
    f = np.zeros(n_dof)
    for wire in wires:
        q = -wire.mass_per_length * g
        n = len(wire.dofs)
        h_all = np.diff(x[wire.first:wire.first + n])
        for d, h in zip(wire.element_dofs(), h_all):
            f[d] += beam_uniform_load(h, q)
    return f
