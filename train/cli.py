"""The ``cpvt train`` and ``cpvt evaluate`` commands: registered into the library's ``cpvt``
command through the ``cpvt_env.commands`` entry point (pyproject.toml), so that the
physics package never imports its applications."""

from __future__ import annotations

import json
import warnings

from cpvt_env.cli import EXIT_OK, _add_parallel, _int_in, _progress_wanted, _speed_list
from cpvt_env.errors import CpvtError, InputError, first_line

ENV_IDS = ("cpvt_env/ActivePantograph-v0", "cpvt_env/ActivePantographCPVT-v0")


def _add_cache(parser, what: str) -> None:
    parser.add_argument("--cache", default=None, metavar="DIR",
                        help=f"cache directory of {what}, read when done before and stored otherwise (passive runs "
                             "in DIR/passive, fits in DIR/fits; default $XDG_CACHE_HOME/cpvt_env)")
    parser.add_argument("--no-cache", action="store_true", help=f"recompute {what}, reading and storing nothing")


def _cache_dir(args) -> str | None:
    """The cache directory of ``--cache``/``--no-cache`` (None: no cache), checked to be
    writable: a one-line error for a given one; the default one, if it cannot be written,
    with a warning instead (the command runs without a cache)."""
    from cpvt_env.io import check_writable_dir
    from cpvt_train.benchmark import default_cache

    if args.no_cache and args.cache is not None:
        raise InputError("--cache and --no-cache: give one of the two")
    if args.no_cache:
        return None
    if args.cache is not None:
        if not str(args.cache).strip():
            raise InputError("--cache: give a directory (or --no-cache)")
        return str(check_writable_dir(args.cache, "--cache"))
    try:
        return str(check_writable_dir(default_cache(), "cache"))
    except InputError as exc:
        warnings.warn(f"{exc}; running without a cache (--cache DIR names another)", RuntimeWarning, stacklevel=2)
        return None


def register(sub, commands: dict) -> None:
    """Adds the parsers of ``train`` and ``evaluate`` to ``sub`` and their handlers to ``commands``."""
    from cpvt_env.cli import NO_OUT_GUARD

    t = sub.add_parser("train", help="train an SB3 controller from a configs/train YAML")
    t.add_argument("--config", required=True, help="configs/train/<algo>_<env>.yaml (NAME or PATH)")
    t.add_argument("--timesteps", type=_int_in("--timesteps", 1, 10**10), default=None,
                   help="total environment steps (default: the config's n_timesteps)")
    t.add_argument("--seed", type=_int_in("--seed", 0, 2**31 - 1), default=None,
                   help="training seed (default 0; with --resume the run's own seed)")
    t.add_argument("--out", default=None, help="output directory (default runs/train, or the --resume directory)")
    t.add_argument("--resume", default=None,
                   help="run directory to continue from its latest complete checkpoint (to the total --timesteps)")
    t.add_argument("--overwrite", action="store_true", help="replace the results of an earlier run in --out")
    t.add_argument("--seeds", default=None, metavar="A-B|A,B,..",
                   help="a training sweep: one run per seed in OUT/seed_N (OUT default runs/train), as local "
                        "processes (--jobs) or Ray tasks, then a summary table (OUT/sweep.json)")
    _add_parallel(t, "seeds of --seeds")
    _add_cache(t, "a residual config's feedforward schedule fits")

    e = sub.add_parser("evaluate", help="a controller against passive across speeds and track classes")
    e.add_argument("--controller", required=True,
                   help="passive, pid, mpc, feedforward, feedforward+pid, feedforward-adaptive (lines), "
                        "feedforward-adaptive+mpc (lines), pretrained, "
                        "pretrained-line, pretrained-line-v4, pretrained-line-v3, pretrained-line-v2, pretrained-line-v1, "
                        "pretrained-schedule, a cpvt train RUN_DIR (its final model), RUN_DIR/eval (best model), a checkpoint "
                        "RUN_DIR/checkpoints/rl_model_N_steps.zip, a model STEM.zip/STEM.policy.pt, or an rl-zoo3 "
                        "output folder logs/ALGO/ENV_N (pickles: needs --trust-pickle), or a scheduled controller's "
                        "scheduled.json or its folder (agents/pretrained_line/README.md)")
    e.add_argument("--env", default="cpvt_env/ActivePantograph-v0", choices=ENV_IDS, metavar="ID",
                   help=f"environment id: {', '.join(ENV_IDS)}")
    e.add_argument("--speeds", type=_speed_list, default=[200.0, 250.0, 300.0, 325.0],
                   help="comma-separated km/h, kept as given")
    e.add_argument("--track-classes", default=None,
                   help="comma-separated FRA classes 1..6 (CPVT env only; default there 1,3,6)")
    e.add_argument("--episodes", type=_int_in("--episodes", 1, 10000), default=1,
                   help="episodes per row (seeds --seed ..); 2 or more give each row's spread")
    e.add_argument("--seed", type=_int_in("--seed", 0, 2**31 - 1), default=0, help="first episode seed")
    e.add_argument("--env-kwargs", default=None, metavar="JSON",
                   help='env options as a JSON object, e.g. \'{"sensor_noise_N": 5}\'')
    e.add_argument("--actuator", default=None, help="actuator preset (default, ideal, harsh); default: the env's "
                   "or the trained model's")
    e.add_argument("--catenary", default=None, help="catenary config NAME or PATH (default: the env's, en50318)")
    e.add_argument("--out", default="runs/evaluate", help="output directory")
    e.add_argument("--json", action="store_true", help="print the JSON result to stdout")
    e.add_argument("--overwrite", action="store_true", help="replace the results of an earlier run in --out")
    e.add_argument("--resume", action="store_true",
                   help="keep the rows an earlier run with the same settings completed in --out, run the rest")
    _add_parallel(e, "(speed, class) rows")
    _add_cache(e, "the controller's feedforward fits")
    e.add_argument("--trust-pickle", action="store_true",
                   help="allow loading an SB3 .zip / vecnormalize.pkl without the safe form (pickles can run code)")

    b = sub.add_parser("benchmark", help="score a controller on a suite of held-out cases (configs/benchmark)")
    b.add_argument("--controller", required=True, help="a controller name or model path, as for evaluate")
    b.add_argument("--suite", required=True, help="suite NAME (configs/benchmark/NAME.yaml: ideal, realistic, "
                   "robustness, trailing, catenaries) or PATH")
    b.add_argument("--seeds", default=None, metavar="A-B|A,B,..",
                   help="episode seeds instead of the suite's test seeds (1000000..); seeds in the training range "
                        "are scored but flagged")
    b.add_argument("--cases", default=None, metavar="NAME,..",
                   help="run only these cases of the suite (e.g. its line cases for a controller that runs on the "
                        "line env only); the summary is over them")
    _add_cache(b, "the passive runs and the feedforward fits")
    b.add_argument("--out", default="runs/benchmark", help="output directory")
    b.add_argument("--json", action="store_true", help="print the scorecard JSON to stdout")
    b.add_argument("--overwrite", action="store_true", help="replace the results of an earlier run in --out")
    b.add_argument("--trust-pickle", action="store_true",
                   help="allow loading an SB3 .zip / vecnormalize.pkl without the safe form (pickles can run code)")
    _add_parallel(b, "scorecard rows")

    commands.update(train=_cmd_train, evaluate=_cmd_evaluate, benchmark=_cmd_benchmark)
    NO_OUT_GUARD.add("train")


def _seed_list(text: str) -> list[int]:
    try:
        if "-" in text:
            a, b = (int(x) for x in text.split("-", 1))
            seeds = list(range(a, b + 1))
        else:
            seeds = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InputError(f"--seeds must be A-B or A,B,... (whole numbers), got {text!r}") from None
    if not seeds or min(seeds) < 0:
        raise InputError(f"--seeds must name at least one seed >= 0, got {text!r}")
    return seeds


def _cmd_benchmark(args) -> int:
    from cpvt_train.benchmark import benchmark, format_card, load_suite, parse_names, select_cases, write_card

    if args.ray_address and args.backend != "ray":
        raise InputError("--ray-address needs --backend ray")
    cache = _cache_dir(args)
    suite = load_suite(args.suite)  # one-line errors before any work
    cases = parse_names(args.cases, "--cases") if args.cases is not None else None
    selected = select_cases(suite, cases) if cases is not None else suite
    seeds = _seed_list(args.seeds) if args.seeds is not None else None
    check_benchmark_cases(args.controller, suite, selected, args.trust_pickle, str(args.suite))
    try:
        card, traces = benchmark(args.controller, args.suite, seeds, args.trust_pickle, args.jobs, args.backend,
                                 args.ray_address, cache, cases)
    except (FileNotFoundError, ValueError) as exc:
        raise InputError(first_line(exc)) from None
    paths = write_card(card, traces, args.out)
    print(json.dumps(card, indent=2) if args.json else format_card(card) + "\nwrote " + ", ".join(map(str, paths)))
    return EXIT_OK


def check_benchmark_cases(controller: str, suite: dict, selected: dict, trust_pickle: bool, label: str) -> None:
    """Every case of ``selected`` (the cases of ``suite`` to run) checked before any episode: the
    controller builds for it, and its env for the row's options and speeds (one build per case).
    One-line :class:`InputError` naming the case; where the controller builds for some of the
    suite's cases but not this one (a controller for the line env only), the ``--cases`` that
    runs those."""
    from cpvt_agents import make_controller
    from cpvt_train.benchmark import _case_options, builds_on_some_env, controller_options, runnable_cases

    for case in selected["cases"]:
        try:
            ctrl = make_controller(controller, trust_pickle, case["env"], _case_options(case))
        except (FileNotFoundError, ValueError) as exc:
            ok, _ = runnable_cases(controller, suite, trust_pickle)
            hint = (f" (--cases {','.join(ok)} runs the cases it can)" if ok else
                    f" (suite {suite['name']} has no case it can run)" if builds_on_some_env(controller, trust_pickle)
                    else "")
            raise InputError(f"case {case['name']}: {first_line(exc)}{hint}") from None
        kw = dict(controller_options(ctrl, case["env"]), **_case_options(case))
        if kw.get("final_metrics") is False:
            raise InputError(f"case {case['name']}: final_metrics must stay true (the scorecard needs them)")
        try:
            _check_env_options(case["env"], kw, case["speeds_kmh"],
                               where=(f"{label}: env_kwargs/actuator", f"{label}: speeds_kmh"))
        except InputError as exc:
            raise InputError(f"case {case['name']}: {exc}") from None


def _cmd_train(args) -> int:
    from cpvt_train.benchmark import check_training_seed
    from cpvt_train.train import train

    for s in (_seed_list(args.seeds) if args.seeds is not None else [args.seed or 0]):
        check_training_seed(s, "--seeds" if args.seeds is not None else "--seed")
    cache = _cache_dir(args)

    if args.seeds is not None:
        from cpvt_train.sweep import sweep

        if args.resume:
            raise InputError("--seeds: resume the runs one by one (--resume OUT/seed_N)")
        table = sweep(args.config, _seed_list(args.seeds), args.timesteps, args.out or "runs/train",
                      args.overwrite, args.jobs, args.backend, args.ray_address, cache)
        print(table)
        return EXIT_OK

    path = train(args.config, args.timesteps, args.seed, args.out, args.resume, progress=_progress_wanted(args),
                 overwrite=args.overwrite, cache_dir=cache)
    print(f"wrote {path}")
    return EXIT_OK


def _cmd_evaluate(args) -> int:
    from gymnasium.error import Error as GymError

    from cpvt_train.evaluate import evaluate, format_table, write

    cache = _cache_dir(args)
    cpvt = "CPVT" in args.env
    if args.track_classes is not None and not cpvt:
        raise InputError(f"--track-classes: {args.env} has no track (use cpvt_env/ActivePantographCPVT-v0)")
    text = args.track_classes if args.track_classes is not None else "1,3,6"
    try:
        classes = [int(c) for c in text.split(",") if c.strip()]
    except ValueError:
        raise InputError(f"--track-classes must be comma-separated integers, got {text!r}") from None
    if any(not 1 <= c <= 6 for c in classes) or not classes:
        raise InputError(f"--track-classes must be in 1..6, got {text!r}")
    if args.ray_address and args.backend != "ray":
        raise InputError("--ray-address needs --backend ray")
    env_kwargs = {}
    if args.env_kwargs is not None:
        try:
            env_kwargs = json.loads(args.env_kwargs)
        except json.JSONDecodeError as exc:
            raise InputError(f"--env-kwargs: not JSON ({exc.msg} at column {exc.colno})") from None
        if not isinstance(env_kwargs, dict):
            raise InputError(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
        for k in ("speed_kmh", "track_class"):
            if k in env_kwargs:
                raise InputError(f"--env-kwargs: {k} is set per row (use --speeds / --track-classes)")
    for k in ("actuator", "catenary"):
        if getattr(args, k) is not None:
            env_kwargs[k] = getattr(args, k)
    _check_env_options(args.env, env_kwargs, args.speeds)
    try:
        res, traces = evaluate(args.controller, args.env, list(args.speeds), classes,
                               args.episodes, args.seed, env_kwargs=env_kwargs, trust_pickle=args.trust_pickle,
                               jobs=args.jobs, backend=args.backend, ray_address=args.ray_address,
                               resume_dir=args.out, resume=args.resume, cache_dir=cache)
    except (FileNotFoundError, ValueError) as exc:
        raise InputError(first_line(exc)) from None
    except GymError as exc:  # unknown environment id
        raise InputError(f"--env: {exc}") from None
    paths = write(res, traces, args.out)
    print(json.dumps(res, indent=2) if args.json else format_table(res) + "\nwrote " + ", ".join(map(str, paths)))
    return EXIT_OK


def _check_env_options(env_id: str, env_kwargs: dict, speeds,
                       where: tuple = ("--env-kwargs/--actuator/--catenary", "--speeds")) -> None:
    """Builds the env once with the options (one-line errors for a bad option) and checks every
    speed against the catenary's wave speed, before any row runs. ``where``: what the messages
    name as the options' and the speeds' source."""
    import gymnasium as gym

    from cpvt_env.envs import is_line_env
    from cpvt_env.simulation import check_speed

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            env = gym.make(env_id, **dict(env_kwargs, speed_kmh=float(max(speeds))))
        except CpvtError as exc:
            raise InputError(f"{where[0]}/{where[1]}: {exc}") from None
        except (ValueError, TypeError) as exc:
            raise InputError(f"{where[0]}: {str(exc).splitlines()[0]}") from None
        if is_line_env(env):  # the line env checks each line's wave speed at reset
            env.close()
            return
        cat = env.unwrapped.cat_cfg
        env.close()
        for v in speeds:
            try:
                check_speed(cat, float(v), warn=False)
            except InputError as exc:
                raise InputError(f"{where[1]}: {exc}") from None


