"""Finite-element building blocks: the tensioned Euler–Bernoulli beam element,
Hermite interpolation, and symmetric banded storage.

Conventions: a beam node carries two DOFs, the vertical displacement ``w`` (m,
positive up) and the rotation ``theta = dw/dx`` (rad). Element DOF order is
``[w_i, theta_i, w_j, theta_j]``.

Symmetric banded storage: ``B[d, i] = A[i, i + d]`` for ``d = 0..bw``; this is
also LAPACK's *lower* storage ``ab[d, i] = A[i + d, i]`` of a symmetric matrix,
so ``scipy.linalg.cholesky_banded(B, lower=True)`` factorises it directly.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit


def beam_stiffness(h: float, EI: float, tension: float) -> np.ndarray:
    """Element stiffness (4x4, N/m and N, N·m units mixed as usual): bending
    ``EI`` (N·m²) plus the geometric stiffness of an axial ``tension`` (N)."""
    kb = EI / h**3 * np.array(
        [
            [12.0, 6 * h, -12.0, 6 * h],
            [6 * h, 4 * h * h, -6 * h, 2 * h * h],
            [-12.0, -6 * h, 12.0, -6 * h],
            [6 * h, 2 * h * h, -6 * h, 4 * h * h],
        ]
    )
    kg = tension / (30.0 * h) * np.array(
        [
            [36.0, 3 * h, -36.0, 3 * h],
            [3 * h, 4 * h * h, -3 * h, -h * h],
            [-36.0, -3 * h, 36.0, -3 * h],
            [3 * h, -h * h, -3 * h, 4 * h * h],
        ]
    )
    return kb + kg


def beam_mass(h: float, mass_per_length: float) -> np.ndarray:
    """Consistent element mass matrix (4x4) of a beam of ``mass_per_length`` kg/m."""
    return mass_per_length * h / 420.0 * np.array(
        [
            [156.0, 22 * h, 54.0, -13 * h],
            [22 * h, 4 * h * h, 13 * h, -3 * h * h],
            [54.0, 13 * h, 156.0, -22 * h],
            [-13 * h, -3 * h * h, -22 * h, 4 * h * h],
        ]
    )


def beam_uniform_load(h: float, q: float) -> np.ndarray:
    """Consistent nodal loads (4,) of a uniform load ``q`` (N/m, positive up)."""
    return q * np.array([h / 2.0, h * h / 12.0, h / 2.0, -h * h / 12.0])


def hermite(xi: float, h: float) -> np.ndarray:
    """Cubic Hermite shape functions (4,) at local coordinate ``xi`` in [0, 1]."""
    xi2, xi3 = xi * xi, xi * xi * xi
    return np.array([1 - 3 * xi2 + 2 * xi3, h * (xi - 2 * xi2 + xi3), 3 * xi2 - 2 * xi3, h * (xi3 - xi2)])


def to_banded(A: sp.spmatrix, bw: int | None = None) -> np.ndarray:
    """Symmetric sparse ``A`` (n x n) to banded storage ``B`` (bw+1, n)."""
    A = sp.coo_matrix(A)
    upper = A.col >= A.row
    rows, cols, vals = A.row[upper], A.col[upper], A.data[upper]
    if bw is None:
        bw = int((cols - rows).max()) if len(rows) else 0
    n = A.shape[0]
    B = np.zeros((bw + 1, n))
    np.add.at(B, (cols - rows, rows), vals)
    return B


def bandwidth(A: sp.spmatrix) -> int:
    """Half bandwidth of a sparse matrix (max |i - j| over non-zeros)."""
    A = sp.coo_matrix(A)
    return int(np.abs(A.col - A.row).max()) if A.nnz else 0


@njit(cache=True)
def banded_inverse_band(Lb, W):
    """The band of half width ``W`` of ``Z = A^-1`` from the banded Cholesky factor of a
    symmetric positive definite ``A`` (lower storage ``Lb[d, i] = L[i+d, i]``, half bandwidth
    ``b = Lb.shape[0] - 1 <= W``): ``Zb[d, i] = Z[i+d, i]`` for ``d <= W``, shape (W+1, n).

    Selected inversion (Takahashi's recurrence) on the unit form ``A = U D U^T``: from the
    last row up, ``Z[j, i] = -sum_k U[k, i] Z[k, j]`` for ``i < j <= i+W`` and
    ``Z[i, i] = 1/D_i - sum_k U[k, i] Z[k, i]``, over ``i < k <= i+b``. Every entry it reads
    lies within the band already computed, so any ``W >= b`` closes on itself; the cost
    is O(n W b)."""
    bp1, n = Lb.shape
    b = bp1 - 1
    if W < b:
        raise ValueError("banded_inverse_band: the band W must be at least the factor's half bandwidth")
    Zb = np.zeros((W + 1, n))
    u = np.zeros(bp1)
    for i in range(n - 1, -1, -1):
        m = min(b, n - 1 - i)
        for d in range(1, m + 1):
            u[d] = Lb[d, i] / Lb[0, i]
        for dj in range(1, min(W, n - 1 - i) + 1):  # Z[i+dj, i]
            j = i + dj
            acc = 0.0
            for dk in range(1, m + 1):
                k = i + dk
                acc += u[dk] * (Zb[k - j, j] if k >= j else Zb[j - k, k])
            Zb[dj, i] = -acc
        acc = 0.0
        for dk in range(1, m + 1):
            acc += u[dk] * Zb[dk, i]
        Zb[0, i] = 1.0 / (Lb[0, i] * Lb[0, i]) - acc
    return Zb


def zero_band_dofs(Bb: np.ndarray, dofs: np.ndarray) -> None:
    """Zero the rows and columns ``dofs`` of a symmetric band in lower storage
    ``Bb[d, i] = B[i+d, i]`` (in place; pinned DOFs decoupled)."""
    n = Bb.shape[1]
    for d in range(Bb.shape[0]):
        Bb[d, dofs[dofs < n - d]] = 0.0
        Bb[d, dofs[dofs >= d] - d] = 0.0
