"""The coupled catenary–pantograph–vehicle–track model (paper Fig. 8).

Two systems on the same time grid, coupled at the pantograph base:

* CP: catenary + pantograph (:class:`~cpvt_env.system.System`), whose bottom
  stage is joined by its spring and damper to the car roof instead of a fixed
  base;
* VT: track (+ bridge decks) + 10-DOF vehicle (:class:`VehicleTrackSystem`),
  four wheel–rail contacts on an irregular rail.

Partitioned scheme, per step: VT advances first (with the pantograph's base
force of the previous step on the car body), then CP advances with the roof
motion at both ends of the step — exact for CP, since its base force is linear
in the roof motion; the only lag is the pantograph's reaction on a 48 t car
body (tens of newtons against ~600 kN), whose effect on the results is measured
in ``docs/validation.md`` by switching it off.
"""

from __future__ import annotations

import math
import time

import numpy as np
from .errors import InputError
from .kernel import BW, Links
from .simulation import Simulation, Stepper
from .system import CoupledSystem, System
from .track import Bridge, build_track
from .vehicle import TC, WHEELSETS, ZC, build_vehicle

PROFILE_PAD_M = 100.0  # m: the irregularity is generated over the wheels' range plus this at both ends
TRACK_MARGIN_M = 20.0  # m of track beyond the outermost wheels (and beyond the run for a full track)


class VehicleTrackSystem(CoupledSystem):
    """Track + vehicle, the reference point being the pantograph's longitudinal position.

    Parameters: validated vehicle, track and simulation configs; the range of the
    reference point ``[x_first, x_last]`` (m); the irregularity (FRA class and seed,
    or a CSV profile) or a perfect track; bridges; the pantograph's static uplift
    (its reaction loads the roof).

    Moving window: a track without bridges or support variations is the same
    structure wherever it starts on a sleeper, so by default only a window
    ``TRACK_MARGIN_M`` behind the last and ahead of the first wheel (plus
    ``window_shift_m``) is modelled; every ``window_shift_m`` of travel the state
    is shifted by whole sleeper bays and the window's surface profile re-sampled,
    reusing the factorisation (``CPVTSimulation``). Ahead of the vehicle the track
    is at rest (the speed is far below the track's critical speed) and behind it
    the rail's motion has died out: ``tests/test_cpvt.py`` checks that the window
    gives the full track's results. ``window=False`` models the whole track.
    """

    def __init__(self, vehicle_cfg: dict, track_cfg: dict, sim_cfg: dict, x_first: float, x_last: float,
                 track_class=None, irregularity=None, seed: int = 0, bridges=(), panto_static_N: float = 0.0,
                 support_scale=None, spectrum: str = "fra", window: bool = True, window_shift_m: float = 20.0):
        self.vehicle_cfg, self.track_cfg = vehicle_cfg, track_cfg
        veh = build_vehicle(vehicle_cfg)
        dp = vehicle_cfg["pantograph_position_m"]
        offsets = veh.wheel_x - dp
        veh.extra_constant[ZC] -= panto_static_N
        veh.extra_constant[TC] -= panto_static_N * dp
        lo = x_first + offsets.min() - TRACK_MARGIN_M
        hi = x_last + offsets.max() + TRACK_MARGIN_M
        # the profile's extent depends only on where the wheels run, so a seed always gives the same rail
        self.profile = profile_for(track_class, irregularity, seed, x_first + offsets.min() - PROFILE_PAD_M,
                                   x_last + offsets.max() + PROFILE_PAD_M, spectrum)
        self.window = bool(window) and not bridges and support_scale is None
        bay = track_cfg["support"]["spacing_m"]
        if self.window:
            self.shift_bays = max(1, int(round(window_shift_m / bay)))
            hi = min(hi, x_first + offsets.max() + TRACK_MARGIN_M + self.shift_bays * bay)
        self.track = build_track(track_cfg, lo, hi, self.profile, bridges, support_scale)
        self.vehicle = veh
        k = vehicle_cfg["wheel_rail_stiffness_N_per_m"]
        contacts = (list(WHEELSETS), list(offsets), [-1.0] * 4, [k] * 4)
        super().__init__(self.track, veh, contacts, sim_cfg)
        if self.profile is not None:
            from scipy.interpolate import CubicSpline

            self._spline = CubicSpline(*self.profile)

    def shifted_data(self, x_nodes: np.ndarray):
        """Kernel data for the window whose nodes are ``x_nodes`` (same structure, new profile)."""
        zs = np.zeros((len(x_nodes), 2))
        if self.profile is not None:
            zs[:, 0], zs[:, 1] = self._spline(x_nodes), self._spline(x_nodes, 1)
        return self.data._replace(xn=x_nodes, zs=zs)


class CPVTSimulation(Simulation):
    """A catenary–pantograph run whose pantograph rides on the vehicle–track model: one run
    of two subsystems (VT stepped first, then CP), linked at the pantograph base.

    The link is the pantograph's bottom spring and damper from the car roof
    (``z_c + lever * theta_c``) to its bottom stage; with ``feedback`` its reaction
    acts back on the car body (force and pitch moment)."""

    def __init__(self, cp_system: System, vt_system: VehicleTrackSystem, speed_kmh: float,
                 start_m: float | None = None, feedback: bool = True, actuators=()):
        if cp_system.n_pantographs != 1:
            raise InputError("the coupled CPVT model carries one pantograph; several pantographs run on the CP model")
        pan = cp_system.panto
        self.vt_system = vt_system
        stage = pan.n_dof - 1
        self._lever = float(vt_system.vehicle_cfg["pantograph_position_m"])
        links = Links(src=np.array([0]), dst=np.array([1]), src_dof=np.array([[ZC, TC]]),
                      src_w=np.array([[1.0, self._lever]]), dst_dof=np.array([stage]),
                      k=np.array([float(pan.config["stages"][-1]["stiffness_N_per_m"])]),
                      c=np.array([float(pan.config["stages"][-1]["damping_Ns_per_m"])]),
                      feedback=np.array([int(bool(feedback))]))
        super().__init__(cp_system, speed_kmh, start_m, actuators, _upstream=[vt_system], _links=links)
        # the window's node positions and profile are this run's own (shifted in place)
        self.data[0] = vt_system.data._replace(xn=vt_system.data.xn.copy(), zs=vt_system.data.zs.copy())
        self._run = None
        self.vt = _SubsystemView(self, 0)
        if vt_system.window:
            bay = vt_system.track_cfg["support"]["spacing_m"]
            # whole steps per shift, rounded down: the window runs ahead of the vehicle by up to one
            # step's travel per shift (0.25 % of the distance at 300 km/h), harmless on lines of a few
            # km; long lines will need shifts scheduled from the distance travelled
            self._shift_steps = max(1, int(vt_system.shift_bays * bay / (self.speed_ms * cp_system.dt)))
            self._steps_to_shift = self._shift_steps

    def _chunk_limit(self, n: int) -> int:
        if not self.vt_system.window or not hasattr(self, "_steps_to_shift"):
            return n
        if self._steps_to_shift == 0 and n > 0:
            self._shift_window()
        return min(n, self._steps_to_shift)

    def _after_chunk(self, done: int) -> None:
        if self.vt_system.window and hasattr(self, "_steps_to_shift"):
            self._steps_to_shift -= done

    def _shift_window(self) -> None:
        """Move the track window forward by ``shift_bays`` sleeper bays (see VehicleTrackSystem)."""
        t0 = time.perf_counter()
        vts = self.vt_system
        n_per = vts.track_cfg["support"]["elements_per_bay"]
        k_nodes = vts.shift_bays * n_per
        s = 4 * k_nodes
        S = self.states[0]
        n = S.u.shape[0]
        for arr in (S.u, S.v, S.a):
            arr[:-s] = arr[s:]
            arr[-s:] = 0.0
        for arr in (S.x1, S.x2):
            arr[BW:BW + n - s] = arr[BW + s:BW + n]
            arr[BW + n - s:BW + n] = 0.0
        fixed = vts.track.fixed_dofs
        for arr in (S.u, S.v, S.a):
            arr[fixed] = 0.0
        for arr in (S.x1, S.x2):
            arr[BW + fixed] = 0.0
        S.c_elem[:] -= k_nodes
        S.c_pelem[:] -= k_nodes
        D = self.data[0]
        x_new = D.xn + vts.shift_bays * vts.track_cfg["support"]["spacing_m"]
        np.copyto(D.xn, x_new)
        np.copyto(D.zs, vts.shifted_data(x_new).zs)
        self._steps_to_shift = self._shift_steps
        self.wall_s += time.perf_counter() - t0

    def _arrays(self):
        return super()._arrays() + [self.data[0].xn, self.data[0].zs]

    def _copy_extra(self) -> None:
        self.data[0] = self.data[0]._replace(xn=self.data[0].xn.copy(), zs=self.data[0].zs.copy())
        self.vt = _SubsystemView(self, 0)

    def snapshot(self) -> dict:
        snap = super().snapshot()
        snap["to_shift"] = getattr(self, "_steps_to_shift", None)
        return snap

    def restore(self, snap: dict) -> None:
        super().restore(snap)
        if snap.get("to_shift") is not None:
            self._steps_to_shift = snap["to_shift"]

    def result(self, section=None, pantograph: int = 0, others: bool = True):
        res = super().result(section, pantograph, others)
        h = self.raw_histories(0)
        xa, xb = res.indicators["section_m"]
        sel = (h["x_m"] >= xa) & (h["x_m"] <= xb)
        veh = self.vt_system.vehicle
        roof = h["body_disp_m"][:, ZC] + self._lever * h["body_disp_m"][:, TC]
        wr = h["contact_forces_N"][sel]
        res.metrics.update({
            "roof_disp_range_mm": float(np.ptp(roof[sel]) * 1e3),
            "wheel_force_max_kN": float(wr.max() / 1e3),
            "wheel_force_min_kN": float(wr.min() / 1e3),
            "wheel_force_range_kN": float(np.ptp(wr) / 1e3),
            "wheel_loss_pct": float(100.0 * np.count_nonzero(wr <= 0.0) / wr.size),
        })
        res.indicators["static_wheel_load_kN"] = float(veh.wheel_loads.mean() / 1e3)
        res.histories["roof_disp_m"] = roof
        res.histories["wheel_forces_N"] = h["contact_forces_N"]
        res.histories["vehicle_disp_m"] = h["body_disp_m"]
        res.histories["rail_surface_at_wheels_m"] = h["surface_at_contacts_m"]
        res.info["vt_n_dof"] = self.vt_system.n_dof
        res.info["vt_build_s"] = self.vt_system.build_s
        res.config["vehicle"] = self.vt_system.vehicle_cfg
        res.config["track"] = self.vt_system.track_cfg
        return res


class _SubsystemView:
    """State and histories of one subsystem of a run (``run.vt``)."""

    def __init__(self, run: Stepper, index: int):
        self._run, self._i = run, index

    @property
    def state(self):
        return self._run.states[self._i]

    @property
    def steps_done(self) -> int:
        return self._run.steps_done

    def raw_histories(self) -> dict:
        return self._run.raw_histories(self._i)


def bridges_from_config(cfg: dict, start_m: float) -> list[Bridge]:
    """The deck(s) of a bridge config from ``start_m``: ``spans`` consecutive spans sharing
    their piers (the deck is held vertically at every pier and continuous over it)."""
    L = cfg["length_m"]
    return [Bridge(start_m=start_m + i * L, length_m=L, youngs_modulus_Pa=cfg["youngs_modulus_Pa"],
                   second_moment_m4=cfg["second_moment_m4"], area_m2=cfg["area_m2"],
                   density_kg_per_m3=cfg["density_kg_per_m3"]) for i in range(cfg.get("spans", 1) or 1)]


def bridge_from_config(cfg: dict, start_m: float) -> Bridge:
    """A single-span bridge (the first span of ``cfg``)."""
    return bridges_from_config(dict(cfg, spans=1), start_m)[0]


def profile_for(track_class, irregularity, seed, x_lo, x_hi, spectrum="fra", dx=0.25):
    """Irregularity profile covering ``[x_lo, x_hi]``: generated (class, seed) or read from CSV."""
    from .irregularity import generate, load_profile_csv

    if irregularity is not None:
        return load_profile_csv(irregularity)
    if track_class is None:
        return None
    length = math.ceil((x_hi - x_lo) + 2.0)
    x, z = generate(length, dx, np.random.default_rng(seed), spectrum, int(track_class))
    return x + (x_lo - 1.0), z


def simulate_cpvt(catenary="en50318", pantograph="en50318", speed_kmh: float = 300.0, *, vehicle="ave_s103",
                  track="seed_table4", track_class=None, irregularity=None, seed: int = 0, bridge=None,
                  bridge_start_m=None, simulation="default", dt=None, element_length=None, start_m=None,
                  feedback: bool = True, window: bool = True, progress: bool = False):
    """One CPVT run (the CP model riding on vehicle and track); see :func:`cpvt_env.simulate`."""
    from .config import load_config
    from .sanity import check_run_size
    from .simulation import check_speed, get_system, resolve_configs

    cat, pan, sim = resolve_configs(catenary, pantograph, simulation, dt, element_length)
    check_speed(cat, speed_kmh, warn=False)
    veh = vehicle if isinstance(vehicle, dict) else load_config("vehicle", vehicle)
    trk = track if isinstance(track, dict) else load_config("track", track)
    check_run_size(cat, pan, sim, speed_kmh, start_m=start_m, vehicle_cfg=veh, track_cfg=trk, full_track=not window or bool(bridge))
    cp = get_system(cat, pan, sim)
    x0 = sim["start_offset_m"] if start_m is None else float(start_m)
    bridges = []
    if bridge is not None:
        bcfg = bridge if isinstance(bridge, dict) else load_config("bridge", bridge)
        total = bcfg["length_m"] * (bcfg.get("spans", 1) or 1)
        if bridge_start_m is None:  # centred on the middle of the analysis section
            from .simulation import default_section
            xa, xb = default_section(cp)
            bridge_start_m = 0.5 * (xa + xb) - 0.5 * total
        bridges.extend(bridges_from_config(bcfg, bridge_start_m))
    vt = VehicleTrackSystem(veh, trk, sim, x0, cp.cat.x[-1], track_class, irregularity, seed, bridges,
                            panto_static_N=pan["static_uplift_N"], window=window)
    run = CPVTSimulation(cp, vt, speed_kmh, x0, feedback)
    run.run(progress)
    return run.result()
