"""The imported packages are this repository's, not the PyPI projects of the same name."""

from pathlib import Path

import envs
import planner
import sim

ROOT = Path(__file__).resolve().parents[1]


def test_packages_come_from_this_repository():
    for mod in (planner, sim, envs):
        assert Path(mod.__file__).resolve().parent.parent == ROOT, mod.__file__


def test_planner_never_imports_simulation_backends():
    for path in (ROOT / "planner").glob("*.py"):
        text = path.read_text()
        assert "import pybullet" not in text and "import gymnasium" not in text, path.name
