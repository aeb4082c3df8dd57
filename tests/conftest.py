"""Shared fixtures: the model is built once per session; randomness is seeded per test."""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
import zlib

import numpy as np
import pytest
from hypothesis import configuration, settings

import hexarot

# Hypothesis keeps nothing in the repository: no example database, and its other caches (the
# constants it collects from the source at collection time) in a temporary directory of this
# process, removed at the end. Derandomized, so an example that fails once fails on every run.
settings.register_profile("hexarot", database=None, derandomize=True)
settings.load_profile("hexarot")
_HYPOTHESIS_HOME: str | None = None


def pytest_configure(config):
    global _HYPOTHESIS_HOME
    _HYPOTHESIS_HOME = tempfile.mkdtemp(prefix="hexarot-hypothesis-")
    configuration.set_hypothesis_home_dir(_HYPOTHESIS_HOME)
    # the URDFs the readers generate go to a cache of this process, not the user's
    os.environ.setdefault("HEXAROT_CACHE_DIR", os.path.join(_HYPOTHESIS_HOME, "cache"))


def pytest_unconfigure(config):
    configuration.set_hypothesis_home_dir(None)
    if _HYPOTHESIS_HOME is not None:
        shutil.rmtree(_HYPOTHESIS_HOME, ignore_errors=True)


@pytest.fixture(scope="session")
def robot() -> hexarot.Hexarot:
    return hexarot.load()


def seed_of(nodeid: str) -> int:
    """A stable seed from a test's id (crc32: the same on every machine, run and worker)."""
    return zlib.crc32(nodeid.encode())


@pytest.fixture
def rng(request) -> np.random.Generator:
    """A generator seeded from the test's own id: its draws do not depend on which tests ran
    before it, on the order, or on how xdist spread the tests over workers."""
    return np.random.default_rng(seed_of(request.node.nodeid))


#: largest error / bound seen by :func:`within`, per label (read by seed-sweep scripts)
RATIOS: dict[str, float] = {}


def within(error: float, bound: float, label: str) -> None:
    """Assert ``error <= bound`` (a NaN error fails), keeping the ratio for seed sweeps."""
    ratio = float(error) / bound
    RATIOS[label] = max(RATIOS.get(label, 0.0), ratio)
    assert ratio <= 1.0, f"{label}: error {error:.3g} > bound {bound:.3g}"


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


def similar(desc, k: float):
    """``desc`` with every length (motor origins, anchors, links, reference position,
    task offset) times ``k``; angles, limits and branches kept."""
    legs = []
    for leg in desc.legs:
        m = np.array(leg.motor_pose)
        m[:3, 3] *= k
        legs.append(dataclasses.replace(leg, motor_pose=m,
                                        platform_anchor=k * np.array(leg.platform_anchor)))
    ref = np.array(desc.reference_pose)
    ref[:3] *= k
    task = None
    if desc.task_offset is not None:
        task = np.array(desc.task_offset)
        task[:3, 3] *= k
    return dataclasses.replace(desc, legs=tuple(legs), crank_length=k * np.array(desc.crank_length),
                               rod_length=k * np.array(desc.rod_length), reference_pose=ref,
                               task_offset=task, name="similar")


@pytest.fixture(scope="module")
def paper():
    """The paper's machine as a 6-RUS description (hexarot.rus6)."""
    from hexarot import rus6

    return rus6.paper_description()


@pytest.fixture(scope="module")
def maker():
    """The shipped maker-scale example (hexarot.rus6_examples)."""
    from hexarot import rus6, rus6_examples

    return rus6.read(rus6_examples.example_path("maker"))


def rus6_poses(rng, desc, n: int, span, ratio_max: float = 0.9, mech=None,
               cond_max: float = 1000.0) -> np.ndarray:
    """``n`` task poses of the 6-RUS ``desc`` drawn uniformly within ``span`` (6 half-widths,
    m and rad) of its reference, every leg's reach ratio below ``ratio_max`` and no joint
    past its limit, and, with ``mech``, the parallel condition number (core measure) below
    ``cond_max``; (n, 6). Raises after 200 draws per pose."""
    from hexarot import rus6

    ref = np.array(desc.reference_pose)
    span = np.asarray(span, float)
    out = []
    for _ in range(200 * n):
        p = ref + rng.uniform(-span, span)
        sol = rus6.inverse_kinematics(desc, p, check=False)
        if sol.reach_ratio.max() >= ratio_max or sol.headroom.min() < 0.0:
            continue
        if mech is not None:
            _, q = mech.inverse_kinematics(p, return_configuration=True)
            if mech.singularity(q).parallel_condition > cond_max:
                continue
        out.append(p)
        if len(out) == n:
            return np.array(out)
    raise RuntimeError("too few poses found")


#: the longest test files (30-45 s of work each on this 2-core VM, measured), run first:
#: `--dist loadfile` hands whole files to the two workers in collection order (with
#: `--no-loadscope-reorder`; by default xdist orders files by their number of tests, which
#: left the full reproduction, 5 tests and 30 s, last on one worker while the other idled)
_LONGEST_FIRST = ("test_notebooks.py", "test_runs.py", "test_report.py", "test_montecarlo.py",
                  "test_visualization.py", "test_assembly_modes.py", "test_figure_pool.py")


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(_LONGEST_FIRST)}
    # a stable sort: the other files, and every file's tests, keep their order
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))
