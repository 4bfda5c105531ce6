"""probe-testbed simulation: pybullet worlds that read a plan's beams, and the campaigns
that check its certified bound over many seeded trials.

The names below are the public API; the modules hold the rest: the physics worlds
(``sim.physics.scene``, ``sim.physics.mesh_scene``, ``sim.physics.beams``,
``sim.physics.spatial_beams``, ``sim.physics.settle``, ``sim.physics.conveyor``, picked
per kind of plan by ``sim.worlds``) and the campaign machinery
(``sim.campaigns.campaign``, ``sim.campaigns.executors``, ``sim.campaigns.records``,
``sim.campaigns.rows``, ``sim.campaigns.summary``). Importing ``sim`` does not start
pybullet.

Examples
--------
>>> import tempfile
>>> from planner import Part, plan
>>> s = plan(Part.builtin("rectangle"), sigma=0.5, eps=0.025, method="bg")
>>> summary = run_campaign(s, 20, tempfile.mkdtemp(), seed=1, progress=False)
>>> summary["trials"], summary["violations"], world_for(s).kind.name
(20, 0, 'planar')
"""

from sim.campaigns.campaign import read_trials, run_campaign, summarize
from sim.campaigns.rows import TrialRecord
from sim.physics.beams import Beams, NoiseModel
from sim.physics.conveyor import ConveyorWorld, validate_conveyor
from sim.physics.scene import Scene
from sim.worlds import World, world_for

__all__ = [
    "run_campaign",
    "summarize",
    "read_trials",
    "Scene",
    "Beams",
    "NoiseModel",
    "TrialRecord",
    "World",
    "world_for",
    "ConveyorWorld",
    "validate_conveyor",
]
