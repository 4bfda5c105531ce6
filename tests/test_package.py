"""The imported packages are this repository's, not the PyPI projects of the same name."""

from pathlib import Path

import envs
import planner
import probe_cli
import sim

ROOT = Path(__file__).resolve().parents[1]


def test_packages_come_from_this_repository():
    for mod in (planner, sim, envs, probe_cli):
        assert Path(mod.__file__).resolve().parent.parent == ROOT, mod.__file__
