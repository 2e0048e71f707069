"""An independent, slow reference integrator for the kernel.

It solves the same discrete equations (generalized-alpha on the assembled
sparse M, C, K of the catenary plus the pantograph, with the unilateral
contact and slack droppers) by semi-smooth Newton on the *full* coupled system
at every step, with sparse LU solves; no windowed inverse, no LDL^T, no small
Schur system. Agreement with the kernel checks those shortcuts.
"""

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from cpvt_env.fem import hermite


def reference_run(system, speed_ms, x0, n_steps, fact_head=0.0):
    """Contact force and head displacement of the (leading) pantograph, (n_steps,) each."""
    lam, heads = reference_run_all(system, speed_ms, x0, n_steps, fact_head)
    return lam[:, 0], heads[:, 0]


def reference_run_all(system, speed_ms, x0, n_steps, fact_head=0.0):
    """Every contact of ``system`` (several pantographs on one catenary): contact forces
    and head displacements, (n_steps, n_contacts) each."""
    cat, pan, ga, dt = system.cat, system.body, system.ga, system.dt
    am, af, g, b = ga
    kc = system.sim_cfg["contact_stiffness_N_per_m"]
    nw, p = cat.n_dof, pan.n_dof
    n = nw + p
    M = sp.block_diag([cat.M, sp.csr_matrix(pan.M)]).tocsc()
    C = sp.block_diag([cat.C, sp.csr_matrix(pan.C)]).tocsc()
    K = sp.block_diag([cat.K, sp.csr_matrix(pan.K)]).tocsc()
    A = (1 - am) * M + (1 - af) * g * dt * C + (1 - af) * b * dt * dt * K
    lo = 4 * cat.dropper_nodes
    up = lo + 2
    kt, kcomp = cat.dropper_k_tension, cat.dropper_k_compression
    delta0 = cat.dropper_tension0 / kt
    c_dof, c_off = system.contacts[0], system.contacts[1]
    heads = [nw + int(d) for d in c_dof]
    fconst = np.zeros(n)
    fconst[nw:] = pan.constant_force(speed_ms)
    fconst[heads[0]] += fact_head

    def contact_geom(x):
        e = cat.element_of(x)
        h = cat.x[e + 1] - cat.x[e]
        N = hermite((x - cat.x[e]) / h, h)
        d = np.array([4 * e, 4 * e + 1, 4 * e + 4, 4 * e + 5])
        zs = N @ np.array([cat.z_contact[e, 0], cat.z_contact[e, 1], cat.z_contact[e + 1, 0], cat.z_contact[e + 1, 1]])
        return d, N, zs

    def nonlinear(u, x):
        """Force vector of contact + dropper corrections and its Jacobian d f / d u."""
        f = np.zeros(n)
        rows, cols, vals = [], [], []
        for head, off in zip(heads, c_off):
            d, N, zs = contact_geom(x + off)
            pen = u[head] - zs - N @ u[d]
            if pen > 0:
                lam = kc * pen
                f[d] += lam * N
                f[head] -= lam
                gvec_idx = np.concatenate([d, [head]])
                gvec = np.concatenate([-N, [1.0]])  # d pen / d u
                force_dir = np.concatenate([N, [-1.0]])
                for i, fi in zip(gvec_idx, force_dir):
                    for j, gj in zip(gvec_idx, gvec):
                        rows.append(i); cols.append(j); vals.append(kc * fi * gj)
        eps = delta0 + u[up] - u[lo]
        slack = eps < 0
        for j in np.nonzero(slack)[0]:
            c = (kcomp[j] - kt[j]) * eps[j]  # true - linear tension
            f[lo[j]] += c
            f[up[j]] -= c
            dk = kcomp[j] - kt[j]
            for i, s_i in ((lo[j], 1.0), (up[j], -1.0)):
                for jj, s_j in ((up[j], 1.0), (lo[j], -1.0)):
                    rows.append(i); cols.append(jj); vals.append(s_i * s_j * dk)
        J = sp.csc_matrix((vals, (rows, cols)), shape=(n, n))
        return f, J

    S0 = system.new_state(speed_ms, x0)
    u = np.concatenate([S0.u, S0.up])
    v = np.zeros(n)
    a = np.zeros(n)
    x_prev = x0
    f_prev, _ = nonlinear(u, x_prev)
    lam_hist = np.zeros((n_steps, len(heads)))
    head_hist = np.zeros((n_steps, len(heads)))
    for k in range(n_steps):
        t1 = (k + 1) * dt
        x1 = x0 + speed_ms * t1
        u_pred = u + dt * v + dt * dt * (0.5 - b) * a
        rhs_lin = (fconst - am * (M @ a) - C @ (v + (1 - af) * dt * (1 - g) * a)
                   - K @ (u + (1 - af) * (dt * v + dt * dt * (0.5 - b) * a)) + af * f_prev)
        an = a.copy()
        for _ in range(60):
            un = u_pred + b * dt * dt * an
            f1, J = nonlinear(un, x1)
            R = A @ an - rhs_lin - (1 - af) * f1
            if np.abs(R).max() < 1e-10 * (1 + np.abs(rhs_lin).max()):
                break
            Jt = (A - (1 - af) * b * dt * dt * J).tocsc()
            an = an - spla.spsolve(Jt, R)
        else:
            raise RuntimeError("reference Newton did not converge")
        u = u_pred + b * dt * dt * an
        v = v + dt * ((1 - g) * a + g * an)
        a = an
        f_prev, _ = nonlinear(u, x1)
        for c, (head, off) in enumerate(zip(heads, c_off)):
            d, N, zs = contact_geom(x1 + off)
            lam_hist[k, c] = max(kc * (u[head] - zs - N @ u[d]), 0.0)
            head_hist[k, c] = u[head]
    return lam_hist, head_hist
