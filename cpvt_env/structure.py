"""The beam structure the kernel integrates (catenary: contact wire, messenger and
stitch wires; track: rail and an optional bridge deck): shared mesh queries.

General DOF map: the structure's DOFs are numbered in any order (node by node
along ``x`` keeps the band narrow); what the kernel needs is

* the *contact line*: the nodes of the beam the contacts run on (contact wire,
  rail) at positions ``x`` (n_node,), with their ``w`` and ``theta`` DOFs in
  ``line_dofs`` (n_node, 2) and the surface profile ``z_contact`` (n_node, 2);
* the bars (droppers): ``bar_dofs`` (n_drop, 2), the ``w`` DOF at the bar's
  contact-line end and at its upper end;
* ``rec_dofs``: DOFs whose displacement is recorded every step.

The classic two-beam layout (node ``k`` carrying ``[w_1, theta_1, w_2,
theta_2]`` at DOFs ``4k .. 4k+3``, bars between the two beams' ``w`` at a node)
is the default when those maps are not given.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .fem import hermite

DOF_PER_NODE = 4
B1_W, B1_TH, B2_W, B2_TH = 0, 1, 2, 3


@dataclass
class BeamStructure:
    """Assembled two-beam structure. Shapes: ``n_node`` nodes, ``n_dof = 4 n_node``, ``n_drop`` bars."""

    config: dict
    x: np.ndarray  # (n_node,) node positions, m
    M: sp.csr_matrix  # (n_dof, n_dof) mass, kg
    K: sp.csr_matrix  # (n_dof, n_dof) stiffness with all bars taut, N/m
    C: sp.csr_matrix  # (n_dof, n_dof) Rayleigh damping, N·s/m
    rayleigh: tuple[float, float]  # (alpha 1/s, beta s)
    fixed_dofs: np.ndarray  # (n_fixed,) DOFs held at zero
    support_nodes: np.ndarray  # (n_rec,) nodes whose beam-1 displacement is recorded
    dropper_nodes: np.ndarray  # (n_drop,) node of every bar
    dropper_k_tension: np.ndarray  # (n_drop,) N/m
    dropper_k_compression: np.ndarray  # (n_drop,) N/m
    dropper_tension0: np.ndarray  # (n_drop,) static tension, N
    z_contact: np.ndarray  # (n_node, 2) surface profile of beam 1 seen by the contacts: height (m) and slope
    info: dict = field(default_factory=dict)
    line_dofs: np.ndarray = None  # (n_node, 2) int: w and theta DOF of each contact-line node (default 4k, 4k+1)
    bar_dofs: np.ndarray = None  # (n_drop, 2) int: contact-line-side and upper w DOF of each bar (default 4k, 4k+2)
    rec_dofs: np.ndarray = None  # (n_rec,) int: recorded DOFs (default: contact-line w at support_nodes)

    def __post_init__(self):
        n_node = len(self.x)
        if self.line_dofs is None:
            k = np.arange(n_node)
            self.line_dofs = np.column_stack([DOF_PER_NODE * k + B1_W, DOF_PER_NODE * k + B1_TH])
        if self.bar_dofs is None:
            kd = np.asarray(self.dropper_nodes, dtype=np.int64)
            self.bar_dofs = np.column_stack([DOF_PER_NODE * kd + B1_W, DOF_PER_NODE * kd + B2_W]).reshape(-1, 2)
        if self.rec_dofs is None:
            self.rec_dofs = self.line_dofs[np.asarray(self.support_nodes, dtype=np.int64), 0]
        self.line_dofs = np.ascontiguousarray(self.line_dofs, dtype=np.int64)
        self.bar_dofs = np.ascontiguousarray(self.bar_dofs, dtype=np.int64).reshape(-1, 2)
        self.rec_dofs = np.ascontiguousarray(self.rec_dofs, dtype=np.int64)

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def n_node(self) -> int:
        return len(self.x)

    @property
    def length(self) -> float:
        return float(self.x[-1] - self.x[0])

    def element_of(self, x: float) -> int:
        """Index of the element containing position ``x`` (m)."""
        e = int(np.searchsorted(self.x, x, side="right") - 1)
        return min(max(e, 0), self.n_node - 2)

    def contact_dofs(self, e: int) -> np.ndarray:
        """The 4 contact-line DOFs of element ``e`` (``[w_e, theta_e, w_e+1, theta_e+1]``)."""
        return np.concatenate([self.line_dofs[e], self.line_dofs[e + 1]])

    def shape_at(self, x: float) -> tuple[np.ndarray, np.ndarray]:
        """(dofs (4,), Hermite weights (4,)) interpolating beam 1 at ``x``."""
        e = self.element_of(x)
        h = self.x[e + 1] - self.x[e]
        return self.contact_dofs(e), hermite((x - self.x[e]) / h, h)

    def static_height(self, x) -> np.ndarray:
        """Surface profile of beam 1 (m) at positions ``x``, Hermite-interpolated."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        out = np.empty_like(x)
        for k, xk in enumerate(x):
            e = self.element_of(xk)
            h = self.x[e + 1] - self.x[e]
            N = hermite((xk - self.x[e]) / h, h)
            z = np.array([self.z_contact[e, 0], self.z_contact[e, 1], self.z_contact[e + 1, 0], self.z_contact[e + 1, 1]])
            out[k] = N @ z
        return out
