"""Command-line interface ``cpvt``.

Exit codes: 0 success (and, for ``validate``, every metric inside its range),
1 a validation metric outside its range, 2 bad input (one-line message on
stderr, no traceback), 3 a numerical failure of the simulation.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path

from .errors import CpvtError, InputError, SimulationError

EXIT_OK, EXIT_FAIL, EXIT_INPUT, EXIT_NUMERIC = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) instead of usage dumps, and every option's
    default in its help text."""

    def __init__(self, *a, **kw):
        kw.setdefault("formatter_class", argparse.ArgumentDefaultsHelpFormatter)
        super().__init__(*a, **kw)

    def error(self, message: str):  # noqa: D401
        raise InputError(f"{self.prog}: {message}")


def _number(name: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None


def _positive_float(name: str):
    def parse(text: str) -> float:
        v = _number(name, text)
        if not math.isfinite(v) or v <= 0:
            raise argparse.ArgumentTypeError(f"{name} must be a positive number, got {text!r}")
        return v
    return parse


def _float_in(name: str, lo: float, hi: float):
    def parse(text: str) -> float:
        v = _number(name, text)
        if not (math.isfinite(v) and lo <= v <= hi):
            raise argparse.ArgumentTypeError(f"{name} must be in {lo:g}..{hi:g}, got {text!r}")
        return v
    return parse


def _window_pair(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        vals = ()
    if len(vals) != 2 or not all(math.isfinite(v) and v >= 150.0 for v in vals):
        raise argparse.ArgumentTypeError(f"--window must be AHEAD_M,BEHIND_M, each >= 150 m, got {text!r}")
    return vals


def _speed_list(text: str) -> list[float]:
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError("--speeds needs a comma-separated list of km/h, e.g. 250,300")
    return [_positive_float("--speeds entry")(p) for p in parts]


# commands that plugins add: name -> handler(args) -> exit code (filled by build_parser)
COMMANDS: dict = {}
# commands main() does not guard --out for (they have none, or guard it themselves)
NO_OUT_GUARD = {"configs"}
PLUGIN_GROUP = "cpvt_env.commands"


def _plugins():
    """``register(subparsers, commands)`` functions of the installed applications (entry-point
    group ``cpvt_env.commands``; this project's ``cpvt_train.cli:register`` adds ``train`` and
    ``evaluate``). The library itself imports none of them."""
    from importlib.metadata import entry_points

    return [ep.load() for ep in sorted(entry_points(group=PLUGIN_GROUP), key=lambda ep: ep.name)]


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = _Parser(prog="cpvt", description="Catenary–pantograph(–vehicle–track) simulator")
    p.add_argument("--version", action="version", version=f"cpvt {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    sub.required = True

    v = sub.add_parser("validate", help="run a code-validation reference case")
    v.add_argument("case", choices=["en50318"], help="reference case")
    v.add_argument("--speeds", type=_speed_list, default=None, help="comma-separated km/h (default: 250,300)")
    v.add_argument("--dt", type=_positive_float("--dt"), default=None, help="time step, s")
    v.add_argument("--element-length", type=_positive_float("--element-length"), default=None, help="max element length, m")
    v.add_argument("--out", default="runs/en50318", help="output directory (default runs/en50318)")
    v.add_argument("--json", action="store_true", help="print the JSON report to stdout")
    v.add_argument("--overwrite", action="store_true", help="replace the results of an earlier run in --out")

    s = sub.add_parser("simulate", help="one passive catenary–pantograph run")
    s.add_argument("--catenary", default="en50318", help="config NAME (configs/catenary/NAME.yaml) or PATH")
    s.add_argument("--pantograph", default="en50318", help="config NAME or PATH")
    s.add_argument("--simulation", default="default", help="numerical settings config NAME or PATH")
    s.add_argument("--speed", type=_positive_float("--speed"), required=True, help="train speed, km/h")
    s.add_argument("--dt", type=_positive_float("--dt"), default=None, help="time step, s")
    s.add_argument("--element-length", type=_positive_float("--element-length"), default=None, help="max element length, m")
    s.add_argument("--vehicle", default=None, help="vehicle config NAME or PATH: runs the coupled CPVT model")
    s.add_argument("--track", default="seed_table4", help="track config NAME or PATH (with --vehicle)")
    s.add_argument("--track-class", type=_int_in("--track-class", 1, 6), default=None,
                   help="FRA irregularity class 1 (worst) .. 6 (best); default: perfect track")
    s.add_argument("--irregularity", default=None, help="CSV profile (x_m,z_m) instead of --track-class")
    s.add_argument("--seed", type=_int_in("--seed", 0, 2**63 - 1), default=0, help="seed of the irregularity")
    s.add_argument("--bridge", default=None, help="bridge config NAME or PATH, centred on the analysis section")
    s.add_argument("--pantographs", type=_int_in("--pantographs", 1, 8), default=1,
                   help="number of identical pantographs on the catenary (CP model; default 1)")
    s.add_argument("--spacing-m", type=_positive_float("--spacing-m"), default=200.0,
                   help="distance between neighbouring pantographs, m (default 200, with --pantographs >= 2)")
    s.add_argument("--line", default=None,
                   help="line config NAME (configs/line/NAME.yaml) or PATH: run along a whole line of tension "
                        "sections (--seed is the line's seed; --catenary does not apply)")
    s.add_argument("--length-km", type=_float_in("--length-km", 0.6, 60.0), default=None,
                   help="line length, km (with --line; default: the line config's length_m)")
    s.add_argument("--window", type=_window_pair, default=None, metavar="AHEAD_M,BEHIND_M",
                   help="with --line: windowed mode, simulate only the spans from BEHIND_M behind the trailing "
                        "pantograph to AHEAD_M ahead of the leading one (default: whole tension sections, exact; "
                        "its error is in docs/validation.md)")
    s.add_argument("--window-ends", choices=("absorbing", "clamped"), default=None,
                   help="with --window: the window's cut ends, absorbing (default: dashpots matched to each "
                        "wire's wave impedance, so waves leave) or clamped (held at the static position; they "
                        "reflect)")
    s.add_argument("--out", default="runs/simulate", help="output directory (default runs/simulate)")
    s.add_argument("--json", action="store_true", help="print the JSON result to stdout")
    s.add_argument("--overwrite", action="store_true", help="replace the results of an earlier run in --out")
    r = sub.add_parser("reproduce", help="the seed paper's Tables 7-10 beside ours")
    r.add_argument("table", choices=["table7", "table8", "table9", "table10"])
    r.add_argument("--speeds", type=_speed_list, default=None, help="subset of 200,250,300,325")
    r.add_argument("--catenary", default="re250_like", help="catenary config NAME or PATH (default re250_like; "
                   "re250_stitched_like: with stitch wires)")
    r.add_argument("--pantograph", default="dsa380_seed", help="pantograph config (default dsa380_seed)")
    r.add_argument("--out", default="runs/reproduce", help="output directory")
    r.add_argument("--json", action="store_true", help="print the JSON to stdout")
    r.add_argument("--overwrite", action="store_true", help="replace the results of an earlier run in --out")
    _add_parallel(r, "speeds")

    for register in _plugins():  # commands of the applications built on the library (cpvt train, evaluate)
        register(sub, COMMANDS)

    c = sub.add_parser("configs", help="list the config names of each kind with their descriptions")
    c.add_argument("kind", nargs="?", default=None, help="one kind (catenary, pantograph, simulation, "
                   "validation, vehicle, track, bridge, train, reference); default: all")

    i = sub.add_parser("irregularity", help="generate a random vertical track profile")
    i.add_argument("--class", dest="track_class", type=_int_in("--class", 1, 6), default=6,
                   help="FRA track class 1 (worst) .. 6 (best); default 6")
    i.add_argument("--length", type=_positive_float("--length"), required=True, help="profile length, m")
    i.add_argument("--dx", type=_positive_float("--dx"), default=0.25, help="sample spacing, m (default 0.25)")
    i.add_argument("--seed", type=_int_in("--seed", 0, 2**63 - 1), default=0, help="seed of the generator")
    i.add_argument("--spectrum", choices=["fra", "german-low", "german-high"], default="fra")
    i.add_argument("--out", default="runs/irregularity", help="output directory")
    i.add_argument("--overwrite", action="store_true", help="replace the results of an earlier run in --out")

    el = sub.add_parser("elasticity", help="static elasticity along a span and its non-uniformity")
    el.add_argument("--catenary", default="en50318", help="catenary config NAME or PATH")
    el.add_argument("--points", type=_int_in("--points", 3, 10000), default=121, help="positions along the span")
    el.add_argument("--out", default="runs/elasticity", help="output directory (elasticity.json, elasticity.png)")
    el.add_argument("--json", action="store_true", help="print the JSON result to stdout")
    el.add_argument("--overwrite", action="store_true", help="replace the results of an earlier run in --out")
    el.add_argument("--without-stitch", action="store_true",
                    help="remove the catenary's stitch wires (their droppers then hang from the messenger)")

    ln = sub.add_parser("line", help="generate a concrete line (tension sections, overlaps, tolerances)")
    ln.add_argument("--config", default="realistic", help="line config NAME (configs/line/NAME.yaml) or PATH")
    ln.add_argument("--seed", type=_int_in("--seed", 0, 2**63 - 1), default=0, help="seed of the line")
    ln.add_argument("--length-km", type=_positive_float("--length-km"), default=None,
                    help="line length, km (0.6..60; default: the config's length_m)")
    ln.add_argument("--out", default="runs/line", help="output directory (line.json, line.png, summary.json)")
    ln.add_argument("--json", action="store_true", help="print the summary JSON to stdout")
    ln.add_argument("--overwrite", action="store_true", help="replace the results of an earlier run in --out")
    return p




def _add_parallel(parser, what: str) -> None:
    parser.add_argument("--jobs", type=_int_in("--jobs", 1, 1024), default=1,
                        help=f"worker processes for the {what} (with --backend ray: local Ray CPUs)")
    parser.add_argument("--backend", choices=["local", "ray"], default="local",
                        help="local processes, or Ray tasks (pip install -e '.[ray]')")
    parser.add_argument("--ray-address", default=None,
                        help="Ray cluster address (from 'ray start --head'); default: start Ray locally")


def _int_in(name: str, lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{name} must be in {lo}..{hi}, got {v}")
        return v
    return parse


def _cmd_elasticity(args) -> int:
    from .elasticity import elasticity, plot_elasticity
    from .io import write_json

    res = elasticity(args.catenary, args.points, without_stitch=args.without_stitch)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [write_json(out / "elasticity.json", res), plot_elasticity(res, out / "elasticity.png")]
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print(f"{res['catenary']}: span {res['span_m'][0]:g}-{res['span_m'][1]:g} m, elasticity "
              f"{res['min_mm_per_N']:.3f}..{res['max_mm_per_N']:.3f} mm/N (mean {res['mean_mm_per_N']:.3f}), "
              f"non-uniformity {res['nonuniformity_pct']:.1f} %")
        print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK


def _cmd_line(args) -> int:
    """Generate the line; write line.json, line.png, the static elasticity of every section
    (elasticity.json with the profiles, elasticity.png; :func:`cpvt_env.line.line_elasticity`,
    meshed at the default simulation config's element length) and summary.json."""
    from .config import load_config
    from .io import write_json
    from .line import LENGTH_RANGE_M, generate_line, line_elasticity, load_line, plot_line, plot_line_elasticity

    length_m = None
    if args.length_km is not None:
        length_m = args.length_km * 1e3
        lo, hi = LENGTH_RANGE_M
        if not lo - 1e-6 <= length_m <= hi + 1e-6:
            raise InputError(f"--length-km must be in {lo / 1e3:g}..{hi / 1e3:g} km, got {args.length_km:g}")
    line = generate_line(load_line(args.config), args.seed, length_m)
    out = Path(args.out)
    paths = [write_json(out / "line.json", line.to_json()), plot_line(line, out / "line.png")]
    el = line_elasticity(line, load_config("simulation", "default")["element_length_m"])
    paths += [write_json(out / "elasticity.json", el), plot_line_elasticity(line, el, out / "elasticity.png")]
    summary = line.summary()
    summary["elasticity"] = {k: v for k, v in el.items() if k != "profiles"}
    summary["files"] = [str(p) for p in paths] + [str(out / "summary.json")]
    paths.append(write_json(out / "summary.json", summary))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        sp = summary["span_m"]
        print(f"{summary['name']} (seed {args.seed}, catenary {summary['catenary']}): {summary['length_m'] / 1e3:.3f} km, "
              f"{summary['sections']} sections, {summary['overlaps']} overlaps, {summary['spans']} spans of "
              f"{sp['min']:.2f}..{sp['max']:.2f} m, {summary['droppers']} droppers, {summary['stitches']} stitch wires")
        print(f"static elasticity (anchor spans skipped, each section's own wire) {el['min_mm_per_N']:.3f}.."
              f"{el['max_mm_per_N']:.3f} mm/N, non-uniformity {el['nonuniformity_pct']:.1f} %")
        print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK


def _cmd_irregularity(args) -> int:
    import numpy as np

    from .io import write_csv_array
    from .irregularity import band_variance, generate
    from .plotting import plot_irregularity

    rng = np.random.default_rng(args.seed)
    x, z = generate(args.length, args.dx, rng, args.spectrum, args.track_class)
    out = Path(args.out)
    csv = out / "irregularity.csv"
    write_csv_array(csv, np.column_stack([x, z]), delimiter=",", fmt="%.9g", header="x_m,z_m", comments="")
    png = plot_irregularity(x, z, args.spectrum, args.track_class, out / "irregularity.png")
    target = math.sqrt(band_variance(args.spectrum, args.track_class))
    label = f"class {args.track_class}" if args.spectrum == "fra" else args.spectrum
    print(f"{args.spectrum} {label}: {len(x)} points over {x[-1] + args.dx:g} m, rms {z.std() * 1e3:.2f} mm "
          f"(target over 1.5-300 m: {target * 1e3:.2f} mm)")
    print(f"wrote {csv}, {png}")
    return EXIT_OK


def _cmd_reproduce(args) -> int:
    from .reproduce import format_table, reproduce, write

    from .parallel import run_tasks

    if args.ray_address and args.backend != "ray":
        raise InputError("--ray-address needs --backend ray")
    if args.speeds is not None:
        bad = [v for v in args.speeds if v != int(v)]
        if bad:
            raise InputError(f"--speeds: the paper's tables have whole km/h (200, 250, 300, 325), not {bad[0]:g}")
    speeds = None if args.speeds is None else [int(v) for v in args.speeds]
    if args.jobs == 1 and args.backend == "local":
        res = reproduce(args.table, speeds, catenary=args.catenary, pantograph=args.pantograph,
                        progress=_progress_wanted(args))
    else:  # one task per speed; the rows concatenated in speed order are the sequential run's
        from .reproduce import paper_tables

        speeds = speeds or list(paper_tables()["speeds_kmh"])
        parts = run_tasks(reproduce, [(args.table, [s], args.catenary, args.pantograph) for s in speeds],
                          args.jobs, args.backend, args.ray_address)
        res = dict(parts[0], rows=[r for part in parts for r in part["rows"]])
    paths = write(res, args.out)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print(format_table(res))
        print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK


def _cmd_configs(args) -> int:
    from .config import config_root, read_yaml_file

    root = config_root()
    kinds = sorted(p.name for p in root.iterdir() if p.is_dir())
    if args.kind is not None and args.kind not in kinds:
        raise InputError(f"configs: unknown kind {args.kind!r} (allowed: {', '.join(kinds)})")
    for kind in [args.kind] if args.kind else kinds:
        print(f"{kind}:")
        for path in sorted((root / kind).glob("*.yaml")):
            try:
                data = read_yaml_file(path)
                desc = data.get("description", "") if isinstance(data, dict) else ""
            except CpvtError as exc:
                desc = f"(unreadable: {exc})"
            print(f"  {path.stem:<34} {' '.join(str(desc or '').split())}")
    return EXIT_OK


def _progress_wanted(args) -> bool:
    return (not getattr(args, "json", False)) and sys.stderr.isatty()


def _cmd_validate(args) -> int:
    from .validation import format_table, validate_en50318, write_report

    report, results = validate_en50318(args.speeds, args.dt, args.element_length, progress=_progress_wanted(args))
    paths = write_report(report, results, args.out)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(format_table(report))
        print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK if report["pass"] else EXIT_FAIL


def _cmd_simulate(args) -> int:
    from .plotting import plot_simulation
    from .simulation import simulate

    vt_only = [f"--{k.replace('_', '-')}" for k in ("track_class", "irregularity", "bridge")
               if getattr(args, k) is not None]
    if args.vehicle is None and vt_only:
        raise InputError(f"{', '.join(vt_only)} needs --vehicle (the CP model has no track)")
    if args.track_class is not None and args.irregularity is not None:
        raise InputError("give either --track-class or --irregularity, not both")
    if args.vehicle is not None and args.pantographs != 1:
        raise InputError("--pantographs: the coupled CPVT model (--vehicle) carries one pantograph")
    if args.line is not None:
        return _simulate_line(args)
    for opt, val in (("--length-km", args.length_km), ("--window", args.window), ("--window-ends", args.window_ends)):
        if val is not None:
            raise InputError(f"{opt} needs --line")
    if args.vehicle is None:
        res = simulate(args.catenary, args.pantograph, args.speed, simulation=args.simulation, dt=args.dt,
                       element_length=args.element_length, pantographs=args.pantographs,
                       spacing_m=args.spacing_m if args.pantographs > 1 else 0.0, progress=_progress_wanted(args))
    else:
        from .cpvt import simulate_cpvt

        res = simulate_cpvt(args.catenary, args.pantograph, args.speed, vehicle=args.vehicle, track=args.track,
                            track_class=args.track_class, irregularity=args.irregularity, seed=args.seed,
                            bridge=args.bridge, simulation=args.simulation, dt=args.dt,
                            element_length=args.element_length, progress=_progress_wanted(args))
    out = Path(args.out)
    paths = res.save(out)
    paths.append(plot_simulation(res, out / "simulation.png"))
    if args.json:
        print(json.dumps(res.to_dict(), indent=2, default=str))
    else:
        m = res.metrics
        print(f"{args.catenary} / {args.pantograph} at {args.speed:g} km/h "
              f"(simulated {res.simulated_s:.2f} s in {res.wall_s:.2f} s, "
              f"real-time factor {res.simulated_s / max(res.wall_s, 1e-12):.1f})")
        for k, v in m.items():
            unit = k.rsplit("_", 1)[-1].replace("pct", "%")
            print(f"  {k:<20} {v:>10.2f} {unit}")
        print(f"  sigma/Fm = {res.indicators['sigma_over_mean']:.3f} (EN 50367 limit 0.3)")
        for p in res.info.get("pantographs", [])[1:]:
            pm = p["metrics"]
            print(f"  trailing at {p['offset_m']:g} m: mean {pm['mean_N']:.2f} N, std {pm['std_N']:.2f} N, "
                  f"min {pm['min_N']:.2f} N, max {pm['max_N']:.2f} N, loss {pm['loss_pct']:.2f} %")
        print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK


def _simulate_line(args) -> int:
    """``cpvt simulate --line``: pantographs along a whole line (cpvt_env.line_sim)."""
    from .line_sim import plot_line_run, simulate_line

    if args.vehicle is not None:
        raise InputError("--line runs the catenary-pantograph model; --vehicle does not apply")
    if args.window_ends is not None and args.window is None:
        raise InputError("--window-ends needs --window (whole tension sections have their anchors as ends)")
    for opt, val, default in (("--catenary", args.catenary, "en50318"), ("--dt", args.dt, None),
                              ("--element-length", args.element_length, None)):
        if val != default:
            raise InputError(f"{opt} does not apply with --line (the line config names its catenary; "
                             f"numerical settings come from --simulation)")
    res, line = simulate_line(args.line, args.pantograph, args.speed, seed=args.seed,
                              length_m=None if args.length_km is None else 1000.0 * args.length_km,
                              simulation=args.simulation, pantographs=args.pantographs,
                              spacing_m=args.spacing_m if args.pantographs > 1 else 0.0,
                              window=args.window, window_ends=args.window_ends or "absorbing",
                              progress=_progress_wanted(args))
    out = Path(args.out)
    paths = res.save(out)
    paths.append(plot_line_run(res, out / "line_run.png"))
    if args.json:
        print(json.dumps(res.to_dict(), indent=2))
        return EXIT_OK
    info = res.info
    print(f"{info['line']['name']} (seed {args.seed}, {line.length_m / 1000:.2f} km, {len(line.sections)} sections, "
          f"{len(line.overlaps)} overlaps) at {args.speed:g} km/h: simulated {res.simulated_s:.1f} s in "
          f"{res.wall_s:.1f} s (builds {res.build_s:.1f} s), real-time factor "
          f"{res.simulated_s / max(res.wall_s, 1e-12):.1f}")
    a, b = info["analysis_m"]
    print(f"  analysis {a:.0f}-{b:.0f} m (run-in and run-out of {info['run_in_spans']} spans or more)")
    print(f"  {'pantograph':<22}{'mean N':>9}{'std N':>8}{'max N':>8}{'min N':>8}{'loss %':>8}")
    for p in res.pantographs:
        m = p["metrics"]
        name = p["position"] + (f" {p['offset_m']:g} m" if p["offset_m"] else "")
        print(f"  {name:<22}{m['mean_N']:>9.2f}{m['std_N']:>8.2f}{m['max_N']:>8.2f}{m['min_N']:>8.2f}"
              f"{m['loss_pct']:>8.2f}")
    print(f"  {'overlap (leading)':<22}{'mid m':>9}{'max N':>8}{'min N':>8}{'loss':>8}{'handover m':>12}")
    for o in res.overlaps:
        q = o["pantographs"][0]
        if q is not None:
            hand = "-" if q["handover_m"] is None else f"{q['handover_m']:.1f}"
            print(f"  {o['index']:<22}{o['mid_m']:>9.1f}{q['max_N']:>8.2f}{q['min_N']:>8.2f}{q['loss_steps']:>8}"
                  f"{hand:>12}")
    print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (also used by ``python -m cpvt_env``)."""
    try:
        args = build_parser().parse_args(argv)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            commands = dict(COMMANDS, validate=_cmd_validate, simulate=_cmd_simulate, irregularity=_cmd_irregularity,
                            elasticity=_cmd_elasticity, reproduce=_cmd_reproduce, configs=_cmd_configs,
                            line=_cmd_line)
            lock = None
            if args.command not in NO_OUT_GUARD:  # train checks its config, then guards --out itself
                from .io import prepare_out_dir

                lock = prepare_out_dir(args.out, args.command, overwrite=args.overwrite,
                                       resume=bool(getattr(args, "resume", False)))
            try:
                code = commands[args.command](args)
                if lock is not None:
                    lock.commit()
            finally:
                if lock is not None:
                    lock.release()
        except SimulationError as exc:
            code = EXIT_NUMERIC
            print(f"error: simulation failed: {exc}", file=sys.stderr)
        except CpvtError as exc:
            code = EXIT_INPUT
            print(f"error: {exc}", file=sys.stderr)
        except OSError as exc:  # a path the user gave: unreadable, unwritable, full disk, name too long
            code = EXIT_INPUT
            where = f" {exc.filename}" if exc.filename else ""
            print(f"error:{where}: {exc.strerror or exc}", file=sys.stderr)
        except MemoryError:
            code = EXIT_INPUT
            print("error: out of memory (the model or run is too large for this machine)", file=sys.stderr)
        finally:
            for msg in dict.fromkeys(str(w.message) for w in caught):  # each warning once (runs repeat them)
                print(f"warning: {msg}", file=sys.stderr)
    return code


def run() -> None:
    sys.exit(main())


if __name__ == "__main__":
    run()
