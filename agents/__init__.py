"""Controllers for the active pantograph environments: one small interface
(``predict(obs) -> action``, ``reset()``), shared by classical and learned ones.

Names (``--controller``): ``passive``, ``pid``, ``feedforward``, ``feedforward+pid``,
``pretrained`` (the shipped residual model), ``pretrained-schedule`` (its
feedforward schedule alone) or a path to an SB3 ``.zip``.
"""

from .base import Controller, PassiveController
from .pid import PIDController
from .feedforward import FeedforwardController
from .sb3 import SB3Controller
from .registry import make_controller

__all__ = ["Controller", "PassiveController", "PIDController", "FeedforwardController", "SB3Controller",
           "make_controller"]
