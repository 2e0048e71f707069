"""Controllers for the active pantograph environments: one small interface
(``predict(obs) -> action``, ``reset()``), shared by classical and learned ones.

Names (``--controller``): ``passive``, ``pid``, ``mpc`` (model-predictive feedback on a model
identified from the simulator, :mod:`cpvt_agents.mpc`), ``feedforward``, ``feedforward+pid``,
``feedforward-adaptive`` (lines only; on the line env ``feedforward`` is the table indexed by
the line database), ``feedforward-adaptive+mpc`` (lines only: the MPC over that adaptive table), ``pretrained`` (= ``pretrained-en50318``, the residual model trained on the
EN 50318 catenary), ``pretrained-line`` (the line controller: scheduled by catenary design, the Re330-like
expert v2 with its schedule learning on-line or the EN 50318 one v3, :mod:`cpvt_agents.scheduled`), ``pretrained-line-v3``, ``pretrained-line-v2``
and ``pretrained-line-v1`` (the line models, v3 and v2 also the experts of ``pretrained-line``),
``pretrained-schedule`` (the first's feedforward schedule alone) or the path of a trained model (``STEM.zip``, loaded from its safe
form ``STEM.policy.pt`` / ``STEM.json`` / ``STEM.norm.npz``; a bare SB3 zip or pickle only with
``trust_pickle=True``, since unpickling can run code: see ``agents/safe_model.py``).
"""

from .base import Controller, PassiveController
from .pid import PIDController
from .feedforward import FeedforwardController
from .sb3 import SB3Controller
from .registry import make_controller

__all__ = ["Controller", "PassiveController", "PIDController", "FeedforwardController", "SB3Controller",
           "make_controller"]
