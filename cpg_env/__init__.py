"""cpg-env: Central Pattern Generators as action spaces for Gymnasium MuJoCo robots.

Importing the package registers every robot with Gymnasium: ``cpg_env/<Robot>-v0`` under CPG
control and ``cpg_env/<Robot>Raw-v0``, its raw-action twin.
"""

from gymnasium.envs.registration import register, registry

from cpg_env.cpg import CPG
from cpg_env.robots import ROBOTS
from cpg_env.wrappers import CPGAction

__all__ = ["CPG", "ENV_IDS", "RAW_ENV_IDS", "RAW_TWIN", "CPGAction"]

RAW_TWIN = {f"cpg_env/{name}-v0": f"cpg_env/{name}Raw-v0" for name in ROBOTS}
ENV_IDS = tuple(RAW_TWIN)
RAW_ENV_IDS = tuple(RAW_TWIN.values())

for _name, _robot in ROBOTS.items():
    for _id, _entry in (
        (f"cpg_env/{_name}-v0", "make_cpg"),
        (RAW_TWIN[f"cpg_env/{_name}-v0"], "make_raw"),
    ):
        if _id not in registry:
            register(
                id=_id,
                entry_point=f"cpg_env.robots:{_entry}",
                kwargs={"robot": _name},
                max_episode_steps=_robot.max_episode_steps,
            )
