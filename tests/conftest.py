"""Shared fixtures: the model is built once per session."""

from __future__ import annotations

import numpy as np
import pytest

import hexarot


@pytest.fixture(scope="session")
def robot() -> hexarot.Hexarot:
    return hexarot.load()


@pytest.fixture(scope="session")
def rng() -> np.random.Generator:
    return np.random.default_rng(20111)


def random_pose(rng: np.random.Generator, robot: hexarot.Hexarot, scale: float = 1.0) -> np.ndarray:
    """A random reachable, well-conditioned pose around the nominal one."""
    for _ in range(1000):
        pose = hexarot.NOMINAL_POSE + scale * rng.uniform(
            [-0.15, -0.15, -0.1, -0.3, -0.3, -0.3], [0.15, 0.15, 0.15, 0.3, 0.3, 0.3]
        )
        sol = robot.singularity(pose) if _reachable(robot, pose) else None
        if sol is not None and sol.condition < 500 and sol.reach_ratio.max() < 0.9:
            return pose
    raise RuntimeError("no reachable random pose found")


def _reachable(robot, pose) -> bool:
    try:
        robot.inverse_kinematics(pose)
    except hexarot.UnreachablePoseError:
        return False
    return True
