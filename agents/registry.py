"""``--controller`` names to controllers."""

from __future__ import annotations

from pathlib import Path

from .base import PassiveController
from .feedforward import FeedforwardController
from .pid import PIDController
from .sb3 import SB3Controller

PRETRAINED = Path(__file__).resolve().parent / "pretrained" / "model.zip"


def make_controller(name: str):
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
        return SB3Controller(PRETRAINED)
    if name.endswith(".zip") or "/" in name:
        return SB3Controller(name)
    raise ValueError(f"unknown controller {name!r} (passive, pid, feedforward, feedforward+pid, pretrained, "
                     "pretrained-schedule, or a .zip)")
