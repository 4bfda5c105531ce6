"""Shared fixtures and the report header with the numeric stack's versions."""

from __future__ import annotations

import numpy as np
import pytest


def pytest_report_header(config):
    import scipy
    import shapely

    try:
        from importlib.metadata import version

        import pybullet  # noqa: F401

        pb = version("pybullet")
    except Exception:  # pragma: no cover - reported, not required for the planner
        pb = "not installed"
    return (
        f"numpy {np.__version__}, scipy {scipy.__version__}, shapely {shapely.__version__}, "
        f"pybullet {pb}"
    )


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def rectangle():
    """The rectangle planned at sigma 0.3, eps 0.025: the campaigns' small test plan."""
    from planner import Part, plan

    return plan(Part.builtin("rectangle"), 0.3, 0.025)
