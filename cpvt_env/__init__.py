"""cpvt_env: coupled catenary–pantograph(–vehicle–track) simulator and Gymnasium
environment for active pantograph control.

Quick start::

    import cpvt_env
    res = cpvt_env.simulate(catenary="en50318", pantograph="en50318", speed_kmh=300)
    print(res.metrics["std_N"])
"""

from .errors import ConfigError, CpvtError, InputError, SimulationError
from .simulation import Result, Simulation, simulate, get_system, resolve_configs
from .system import System

__version__ = "0.1.0"


def _register_envs() -> None:
    from gymnasium.envs.registration import register, registry

    # the namespaced ids, and the bare ids that the "cpvt_env:ActivePantograph-v0" form
    # (which imports the module, then makes the id after the colon) needs in subprocesses
    for name, entry, vec in (
            ("ActivePantograph-v0", "cpvt_env.envs:ActivePantographEnv", "cpvt_env.envs:make_vector_env"),
            ("ActivePantographCPVT-v0", "cpvt_env.envs:ActivePantographCPVTEnv", "cpvt_env.envs:make_vector_env_cpvt")):
        for env_id in (f"cpvt_env/{name}", name):
            if env_id not in registry:
                register(id=env_id, entry_point=entry, vector_entry_point=vec)


_register_envs()

__all__ = [
    "ConfigError", "CpvtError", "InputError", "SimulationError", "Result", "Simulation", "System",
    "simulate", "get_system", "resolve_configs", "__version__",
]
