"""``--controller`` names to controllers."""

from __future__ import annotations

from pathlib import Path

from cpvt_env import LINE_ENV_ID

from .base import PassiveController
from .feedforward import FeedforwardController
from .pid import PIDController
from .sb3 import SB3Controller

# the shipped controller in the safe form (agents/safe_model.py): weights, settings and statistics, no pickle
PRETRAINED = Path(__file__).resolve().parent / "pretrained" / "model.policy.pt"
# the shipped line controller (agents/pretrained_line/README.md): scheduled by catenary design, the expert of the
# Re330-like catenary (v2) or of the EN 50318 one (v3) by the catenary's elasticity non-uniformity (agents/scheduled.py)
PRETRAINED_LINE = Path(__file__).resolve().parent / "pretrained_line" / "scheduled.json"
# the line model shipped before it (agents/pretrained_line_v3/README.md): TD3 residual over the line schedules,
# batched line envs, a 3 : 1 mix of realistic and EN 50318 lines, quasi-static force target
PRETRAINED_LINE_V3 = Path(__file__).resolve().parent / "pretrained_line_v3" / "model.policy.pt"
# the one before (agents/pretrained_line_v2/README.md): realistic lines only; the Re330-like expert of pretrained-line
PRETRAINED_LINE_V2 = Path(__file__).resolve().parent / "pretrained_line_v2" / "model.policy.pt"
# trained over the base it runs over (agents/pretrained_line_v4/README.md): v2's training with its schedule learning
# on-line under the policy; lost the selection of 2026-12-24, kept for comparison
PRETRAINED_LINE_V4 = Path(__file__).resolve().parent / "pretrained_line_v4" / "model.policy.pt"
# the earlier line controller (agents/pretrained_line_v1/README.md): one env, a fixed 120 N target; for comparison
PRETRAINED_LINE_V1 = Path(__file__).resolve().parent / "pretrained_line_v1" / "model.policy.pt"


def make_controller(name: str, trust_pickle: bool = False, env_id: str | None = None,
                    env_kwargs: dict | None = None):
    """A controller by name, or the trained model at a path (``.zip``, ``.policy.pt`` or the
    stem; a folder with a ``scheduled.json``): its safe form is loaded; an SB3 zip or pickle only
    with ``trust_pickle=True`` (a scheduled controller's experts: the safe form only).

    With ``env_kwargs`` (the options the env will be built with, besides the controller's own)
    a scheduled controller (``pretrained-line``; :mod:`cpvt_agents.scheduled`) gives its expert
    for that env (``for_env``), whose ``env_options()`` then build it; other controllers are
    returned as they are.

    ``env_id`` picks the variant a name means on that env: on the line env
    (``cpvt_env/ActivePantographLine-v0``) ``feedforward`` is the ILC table indexed by the line
    database (:class:`~cpvt_agents.line_feedforward.LineFeedforwardController`), fitted on
    training lines; ``feedforward-adaptive`` (line env only) keeps learning span by span;
    ``feedforward-adaptive+mpc`` (line env only) adds model-predictive feedback on a model
    identified from the simulator (:mod:`cpvt_agents.mpc`; ``mpc``: that feedback alone); ``pid``
    takes the gains searched on training lines (Kp 0.2, Kd 0.025 s)."""
    ctrl = _by_name(name, trust_pickle, env_id)
    if env_kwargs is None:
        return ctrl
    if env_id is None:
        raise ValueError("make_controller: env_kwargs needs the env_id they are for")
    return ctrl.for_env(env_id, env_kwargs)


def _by_name(name: str, trust_pickle: bool, env_id: str | None):
    if name == "passive":
        return PassiveController()
    on_line = env_id == LINE_ENV_ID
    if name == "pid":
        # on lines the gains of the search on training lines (studies/pid_search_line.py, docs/control.md):
        # the best sigma among gains at least 4x below the Kp where the loop degrades (1.6)
        return PIDController(kp=0.2, kd=0.025) if on_line else PIDController()
    if name in ("feedforward", "feedforward+pid", "feedforward-adaptive") and on_line:
        from .line_feedforward import AdaptiveLineFeedforward, LineFeedforwardController

        return {"feedforward": LineFeedforwardController, "feedforward+pid": lambda: LineFeedforwardController(kp=0.1),
                "feedforward-adaptive": AdaptiveLineFeedforward}[name]()
    if name == "mpc":
        from .mpc import MPCController

        return MPCController()
    if name == "feedforward-adaptive+mpc" and on_line:
        from .line_feedforward import AdaptiveLineFeedforward
        from .mpc import MPCController

        # rho, rho_delta: stage 1 of studies/mpc_search.py (stage 3 has no pick over the base: agents/mpc.py)
        return MPCController(rho=1.0, rho_delta=0.0, base=AdaptiveLineFeedforward())
    if name in ("feedforward-adaptive", "feedforward-adaptive+mpc"):
        raise ValueError(f"{name} runs on the line env only (cpvt_env/ActivePantographLine-v0): "
                         "it learns from span to span of a generated line")
    if name == "feedforward":
        return FeedforwardController()
    if name == "feedforward+pid":
        return FeedforwardController(kp=0.1)
    if name == "pretrained-schedule":  # the shipped controller's feedforward alone (no policy)
        from .feedforward import FeedforwardSchedule

        path = PRETRAINED.with_name("feedforward_schedule.npz")
        if not path.is_file():
            raise FileNotFoundError(f"pretrained schedule missing: {path}")
        return FeedforwardSchedule.load(path)
    if name == "pretrained-line":
        from .scheduled import ScheduledController

        if not PRETRAINED_LINE.is_file():
            raise FileNotFoundError(f"pretrained line controller missing: {PRETRAINED_LINE}")
        return ScheduledController(PRETRAINED_LINE, label=name)
    if name in ("pretrained-line-v4", "pretrained-line-v3", "pretrained-line-v2", "pretrained-line-v1"):
        path = {"pretrained-line-v4": PRETRAINED_LINE_V4, "pretrained-line-v3": PRETRAINED_LINE_V3,
                "pretrained-line-v2": PRETRAINED_LINE_V2, "pretrained-line-v1": PRETRAINED_LINE_V1}[name]
        if not path.is_file():
            raise FileNotFoundError(f"pretrained line model missing: {path} "
                                    f"({path.parent.relative_to(path.parents[2])}/README.md says how to rebuild it)")
        return SB3Controller(path)  # never a pickle
    if name in ("pretrained", "pretrained-en50318"):
        if not PRETRAINED.is_file():
            raise FileNotFoundError(f"pretrained model missing: {PRETRAINED} "
                                    "(agents/pretrained/README.md says how to rebuild it)")
        return SB3Controller(PRETRAINED)  # never a pickle
    manifest = Path(name) if Path(name).name == "scheduled.json" else Path(name) / "scheduled.json"
    if manifest.is_file():
        from .scheduled import ScheduledController

        return ScheduledController(manifest)
    if Path(name).is_dir():
        model, zoo = resolve_model_dir(Path(name))
        return SB3Controller(model, trust_pickle=trust_pickle, zoo_params=zoo)
    if name.endswith((".zip", ".pt")) or "/" in name:
        zoo = _zoo_params(Path(name))
        return SB3Controller(name, trust_pickle=trust_pickle, zoo_params=zoo)
    raise ValueError(f"unknown controller {name!r} (passive, pid, mpc, feedforward, feedforward+pid, feedforward-adaptive, "
                     "feedforward-adaptive+mpc, "
                     "pretrained (= pretrained-en50318), pretrained-line, pretrained-line-v4, pretrained-line-v3, "
                     "pretrained-line-v2, pretrained-line-v1, pretrained-schedule, a folder with a scheduled.json, or a model path: "
                     "STEM.zip with STEM.policy.pt and STEM.json beside it)")


def _zoo_params(model: Path) -> Path | None:
    """The parameter folder of an rl-zoo3 run a model file lies in (``ENV/`` with config.yml), or None."""
    for d in model.parent.iterdir() if model.parent.is_dir() else ():
        if d.is_dir() and (d / "config.yml").is_file() and (d / "args.yml").is_file():
            return d
    return None


def resolve_model_dir(d: Path) -> tuple[Path, Path | None]:
    """(model path, rl-zoo3 parameter folder or None) of a folder given as ``--controller``:
    a ``cpvt train`` run directory (its final ``model``; ``eval/`` gives ``best_model``), or an
    rl-zoo3 output folder (``logs/ALGO/ENV_N/``: ``ENV.zip``, else ``best_model.zip``, with
    ``ENV/config.yml`` and ``ENV/vecnormalize.pkl``)."""
    for stem in ("model", "best_model"):
        if (d / f"{stem}.policy.pt").is_file() or (d / f"{stem}.zip").is_file():
            if stem == "model" or _zoo_params(d / "x") is None:
                return d / f"{stem}.zip", None
    zoo = _zoo_params(d / "x")
    if zoo is not None:
        final = d / f"{zoo.name}.zip"
        for cand in (final, d / "best_model.zip"):
            if cand.is_file():
                return cand, zoo
        raise FileNotFoundError(f"--controller {d}: rl-zoo3 folder without {final.name} or best_model.zip")
    raise FileNotFoundError(f"--controller {d}: no model in this folder (a cpvt train run has model.zip and "
                            "model.policy.pt, its eval/ best_model.*; an rl-zoo3 run ENV.zip and ENV/config.yml; a scheduled "
                            "controller scheduled.json)")
