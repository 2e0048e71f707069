"""EN 50317 / EN 50318 post-processing of a contact-force history.

* the contact force is low-pass filtered (Butterworth, ``cutoff_Hz``; applied
  forward and backward when ``zero_phase`` so no phase shift is introduced,
  which squares the magnitude response) over the whole run, then the analysis
  section ``[x_a, x_b]`` is cut out;
* mean ``Fm``, standard deviation ``sigma`` (population), statistical extremes
  ``Fm +- 3 sigma``, actual max / min of the filtered force;
* loss of contact: share of time steps in the section with zero (unfiltered)
  contact force, in %;
* uplift: maximum rise of the contact wire at the supports inside the section
  (ends included) over the whole run, in mm;
* range of the pantograph head displacement in the section, in mm;
* EN 50367-style indicators: ``sigma / Fm`` against 0.3 and ``Fm - 3 sigma > 0``.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfilt, sosfiltfilt

from .errors import InputError

METRIC_KEYS = ("mean_N", "std_N", "stat_max_N", "stat_min_N", "max_N", "min_N", "uplift_max_mm", "loss_pct")
EN50367_SIGMA_RATIO_LIMIT = 0.3  # EN 50367 / TSI Energy: sigma_max = 0.3 Fm (domain notes §3)


def lowpass(force: np.ndarray, dt: float, cutoff_hz: float, order: int, zero_phase: bool) -> np.ndarray:
    """Butterworth low-pass of a uniformly sampled signal (time step ``dt`` s)."""
    fs = 1.0 / dt
    if len(force) < 2:  # nothing to filter (a run of one step)
        return np.array(force, dtype=float, copy=True)
    if cutoff_hz >= 0.5 * fs:  # the filter cannot be applied: refuse rather than return the raw force
        raise InputError(f"the {cutoff_hz:g} Hz analysis low-pass (filter.cutoff_Hz) needs a time step below "
                         f"1 / (2 x {cutoff_hz:g} Hz) = {0.5 / cutoff_hz:g} s, got {dt:g} s")
    sos = butter(order, cutoff_hz, btype="low", fs=fs, output="sos")
    if zero_phase:
        return sosfiltfilt(sos, force)
    return sosfilt(sos, force)


def contact_metrics(
    t: np.ndarray,
    x: np.ndarray,
    force: np.ndarray,
    head_disp: np.ndarray,
    support_x: np.ndarray,
    support_uplift: np.ndarray,
    section: tuple[float, float],
    filter_cfg: dict,
) -> tuple[dict, np.ndarray]:
    """Metrics over ``section`` (m) and the filtered force over the whole run.

    Shapes: ``t, x, force, head_disp`` (m,); ``support_x`` (n_sup,);
    ``support_uplift`` (m, n_sup) contact-wire displacement at the supports (m).
    """
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    filt = lowpass(force, dt, filter_cfg["cutoff_Hz"], filter_cfg["order"], filter_cfg["zero_phase"])
    xa, xb = section
    sel = (x >= xa) & (x <= xb)
    if not np.any(sel):
        raise InputError(f"analysis section [{xa}, {xb}] m contains no samples")
    f = filt[sel]
    fm = float(f.mean())
    sd = float(f.std())
    in_sec = (support_x >= xa - 1e-9) & (support_x <= xb + 1e-9)
    uplift_each = support_uplift[:, in_sec].max(axis=0) * 1e3 if np.any(in_sec) else np.zeros(0)
    raw = force[sel]
    lost = raw <= 0.0
    events = int(np.count_nonzero(lost[1:] & ~lost[:-1]) + (1 if lost[0] else 0))
    hd = head_disp[sel]
    metrics = {
        "mean_N": fm,
        "std_N": sd,
        "stat_max_N": fm + 3.0 * sd,
        "stat_min_N": fm - 3.0 * sd,
        "max_N": float(f.max()),
        "min_N": float(f.min()),
        "uplift_max_mm": float(uplift_each.max()) if len(uplift_each) else float("nan"),
        "loss_pct": float(100.0 * np.count_nonzero(lost) / len(raw)),
        "panto_disp_range_mm": float((hd.max() - hd.min()) * 1e3),
    }
    indicators = {
        "sigma_over_mean": sd / fm if fm != 0 else float("inf"),
        "sigma_over_mean_limit": EN50367_SIGMA_RATIO_LIMIT,
        "sigma_over_mean_ok": bool(sd / fm <= EN50367_SIGMA_RATIO_LIMIT) if fm > 0 else False,
        "stat_min_positive": bool(fm - 3.0 * sd > 0.0),
        "loss_events": events,
        "raw_std_N": float(raw.std()),
        "uplift_at_supports_mm": [float(u) for u in uplift_each],
        "uplift_support_x_m": [float(s) for s in support_x[in_sec]],
        "section_m": [float(xa), float(xb)],
    }
    return {"metrics": metrics, "indicators": indicators}, filt
