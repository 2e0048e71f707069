"""``--controller`` names to controllers."""

from __future__ import annotations

from pathlib import Path

from .base import PassiveController
from .feedforward import FeedforwardController
from .pid import PIDController
from .sb3 import SB3Controller

# the shipped controller in the safe form (agents/safe_model.py): weights, settings and statistics, no pickle
PRETRAINED = Path(__file__).resolve().parent / "pretrained" / "model.policy.pt"


def make_controller(name: str, trust_pickle: bool = False):
    """A controller by name, or the trained model at a path (``.zip``, ``.policy.pt`` or the
    stem): its safe form is loaded; an SB3 zip or pickle only with ``trust_pickle=True``."""
    if name == "passive":
        return PassiveController()
    if name == "pid":
        return PIDController()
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
    if name == "pretrained":
        if not PRETRAINED.is_file():
            raise FileNotFoundError(f"pretrained model missing: {PRETRAINED} "
                                    "(agents/pretrained/README.md says how to rebuild it)")
        return SB3Controller(PRETRAINED)  # never a pickle
    if name.endswith((".zip", ".pt")) or "/" in name:
        return SB3Controller(name, trust_pickle=trust_pickle)
    raise ValueError(f"unknown controller {name!r} (passive, pid, feedforward, feedforward+pid, pretrained, "
                     "pretrained-schedule, or a model path: STEM.zip with STEM.policy.pt and STEM.json beside it)")
