"""PNG figures of runs (matplotlib ``Figure`` objects; the global backend is left alone)."""

from __future__ import annotations

from .io import savefig  # through a temporary file and a rename

from pathlib import Path

class _NoPyplot:
    """``plt.subplots``/``plt.close`` on ``matplotlib.figure.Figure`` objects (Agg canvas via
    ``savefig``): library code never imports pyplot nor switches the user's backend."""

    @staticmethod
    def subplots(*args, figsize=None, **kw):
        from matplotlib.figure import Figure

        fig = Figure(figsize=figsize)
        return fig, fig.subplots(*args, **kw)

    @staticmethod
    def close(fig) -> None:
        pass


plt = _NoPyplot()


def _section(res):
    return res.indicators["section_m"]


def plot_contact_force(results: dict, path: Path) -> Path:
    """Contact force (raw and 20 Hz filtered) against position, one panel per speed."""
    speeds = sorted(results)
    fig, axes = plt.subplots(len(speeds), 1, figsize=(10, 3.2 * len(speeds)), squeeze=False)
    for ax, s in zip(axes[:, 0], speeds):
        res = results[s]
        h = res.histories
        xa, xb = _section(res)
        ax.plot(h["x_m"], h["contact_force_N"], lw=0.5, color="0.6", label="raw")
        ax.plot(h["x_m"], h["contact_force_filtered_N"], lw=1.0, color="C0", label="filtered (20 Hz)")
        ax.axvspan(xa, xb, color="C1", alpha=0.08, label="analysis section")
        ax.axhline(res.metrics["mean_N"], color="C3", lw=0.8, ls="--", label=f"mean {res.metrics['mean_N']:.1f} N")
        ax.set_xlim(h["x_m"][0], h["x_m"][-1])
        in_sec = (h["x_m"] >= xa) & (h["x_m"] <= xb)
        ax.set_ylim(min(0.0, h["contact_force_N"][in_sec].min()), 1.4 * h["contact_force_N"][in_sec].max())
        ax.set_ylabel("contact force (N)")
        ax.set_title(f"{s:g} km/h: sigma = {res.metrics['std_N']:.1f} N")
        ax.legend(loc="upper right", fontsize=8, ncol=4)
    axes[-1, 0].set_xlabel("position along the line (m)")
    fig.tight_layout()
    savefig(fig, path, dpi=110)
    plt.close(fig)
    return path


def plot_support_uplift(results: dict, path: Path) -> Path:
    """Contact-wire uplift at the supports in the analysis section against time."""
    speeds = sorted(results)
    fig, axes = plt.subplots(1, len(speeds), figsize=(5.5 * len(speeds), 3.5), squeeze=False)
    for ax, s in zip(axes[0], speeds):
        res = results[s]
        h = res.histories
        xa, xb = _section(res)
        for k, x in enumerate(res.info["support_x_m"]):
            if xa - 1e-9 <= x <= xb + 1e-9:
                ax.plot(h["t_s"], h["support_uplift_m"][:, k] * 1e3, lw=1.0, label=f"support at {x:g} m")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("uplift (mm)")
        ax.set_title(f"{s:g} km/h: max {res.metrics['uplift_max_mm']:.1f} mm")
        ax.legend(fontsize=8)
    fig.tight_layout()
    savefig(fig, path, dpi=110)
    plt.close(fig)
    return path


def plot_simulation(res, path: Path) -> Path:
    """Contact force and pantograph head displacement of one run."""
    h = res.histories
    xa, xb = _section(res)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    a1.plot(h["x_m"], h["contact_force_N"], lw=0.5, color="0.6", label="raw")
    a1.plot(h["x_m"], h["contact_force_filtered_N"], lw=1.0, label="filtered")
    a1.axvspan(xa, xb, color="C1", alpha=0.08, label="analysis section")
    in_sec = (h["x_m"] >= xa) & (h["x_m"] <= xb)
    a1.set_ylim(min(0.0, h["contact_force_N"][in_sec].min()), 1.4 * h["contact_force_N"][in_sec].max())
    a1.set_ylabel("contact force (N)")
    a1.legend(fontsize=8, loc="upper right")
    a2.plot(h["x_m"], h["panto_disp_m"][:, 0] * 1e3, lw=1.0, label="head")
    a2.plot(h["x_m"], h["wire_height_at_contact_m"] * 1e3, lw=0.8, ls="--", label="contact wire at the contact point")
    a2.set_ylabel("height (mm)")
    a2.set_xlabel("position along the line (m)")
    a2.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    savefig(fig, path, dpi=110)
    plt.close(fig)
    return path


def plot_irregularity(x, z, spectrum: str, track_class: int, path: Path) -> Path:
    """Profile and its Welch PSD estimate against the target PSD (as the paper's Fig. 5)."""
    import numpy as np

    from .irregularity import DEFAULT_BAND_M, psd, welch_psd

    dx = float(x[1] - x[0])
    f, G = welch_psd(z, dx)
    band = (f >= 1 / DEFAULT_BAND_M[1]) & (f <= 1 / DEFAULT_BAND_M[0])
    ft = np.geomspace(1 / DEFAULT_BAND_M[1], 1 / DEFAULT_BAND_M[0], 400)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4))
    a1.plot(x, z * 1e3, lw=0.6)
    a1.set_xlabel("x (m)")
    a1.set_ylabel("vertical irregularity (mm)")
    label = f"FRA class {track_class}" if spectrum == "fra" else spectrum
    a1.set_title(f"{label}: rms {z.std() * 1e3:.2f} mm")
    a2.loglog(f[band], G[band], lw=0.8, label="estimated (Welch)")
    a2.loglog(ft, psd(ft, spectrum, track_class), lw=1.5, color="C3", label="target")
    a2.set_xlabel("spatial frequency (cycles/m)")
    a2.set_ylabel("PSD (m²/(cycle/m))")
    a2.legend()
    fig.tight_layout()
    savefig(fig, path, dpi=110)
    plt.close(fig)
    return path
