"""probe-testbed gymnasium environments for sensor-placement agents.

Importing this package registers the environments (Gymnasium 1.x loads no plugin entry
points), so ``gymnasium.make("envs:ProbeTestbed/ProbePlacement-v0")`` works without a
prior import. Planar parts (polygons with arcs): ``ProbePlacement-v0``,
``ActiveProbing-v0``, ``ConveyorPlacement-v0``; spatial parts (meshes, 6-DOF poses):
``SpatialProbePlacement-v0`` and ``SpatialActiveProbing-v0``, the same code with the
:data:`envs.spatial_episode.SPATIAL` episode kind.

Examples
--------
>>> import gymnasium as gym
>>> import envs
>>> env = gym.make("ProbeTestbed/ProbePlacement-v0")
>>> obs, info = env.reset(seed=0)
>>> sorted(obs), info["action_mask"].dtype.name
(['candidates', 'global'], 'int8')
>>> env = gym.make("ProbeTestbed/SpatialProbePlacement-v0", parts=["l-bracket"])
>>> obs, info = env.reset(seed=0)
>>> obs["candidates"].shape, info["part"]
((896,), 'l-bracket')
"""

from gymnasium.envs.registration import register, registry

from envs.active import ActiveProbingEnv
from envs.conveyor import ConveyorPlacementEnv
from envs.errors import EnvArgumentError, ResetNeeded
from envs.placement import ProbePlacementEnv
from envs.spatial_active import SpatialActiveProbingEnv
from envs.spatial_placement import SpatialProbePlacementEnv

__all__ = [
    "ENV_IDS",
    "PLANAR_ENV_IDS",
    "SPATIAL_ENV_IDS",
    "ProbePlacementEnv",
    "ActiveProbingEnv",
    "ConveyorPlacementEnv",
    "SpatialProbePlacementEnv",
    "SpatialActiveProbingEnv",
    "EnvArgumentError",
    "ResetNeeded",
]

#: The environments of planar parts (polygons with arcs).
PLANAR_ENV_IDS = (
    "ProbeTestbed/ProbePlacement-v0",
    "ProbeTestbed/ActiveProbing-v0",
    "ProbeTestbed/ConveyorPlacement-v0",
)
#: The environments of spatial parts (meshes, 6-DOF poses).
SPATIAL_ENV_IDS = (
    "ProbeTestbed/SpatialProbePlacement-v0",
    "ProbeTestbed/SpatialActiveProbing-v0",
)
#: The registered environment ids (the planar ones first, in their old order).
ENV_IDS = PLANAR_ENV_IDS + SPATIAL_ENV_IDS
_ENTRY_POINTS = (
    "envs.placement:ProbePlacementEnv",
    "envs.active:ActiveProbingEnv",
    "envs.conveyor:ConveyorPlacementEnv",
    "envs.spatial_placement:SpatialProbePlacementEnv",
    "envs.spatial_active:SpatialActiveProbingEnv",
)

for _id, _entry in zip(ENV_IDS, _ENTRY_POINTS, strict=True):
    if _id not in registry:
        register(id=_id, entry_point=_entry, max_episode_steps=None)
