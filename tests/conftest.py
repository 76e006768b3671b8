"""Shared fixtures: the built-in robots' models and a seeded random generator."""

from __future__ import annotations

import numpy as np
import pytest

from uneven.model.planar import NB, PlanarModel
from uneven.model.robot import load_robot

ROBOTS = ["tamegaya-table1", "tamegaya-table2"]


@pytest.fixture(
    params=[(name, massless) for name in ROBOTS for massless in (False, True)],
    ids=lambda p: f"{p[0]}-{'massless' if p[1] else 'massive'}-foot",
)
def model(request) -> PlanarModel:
    name, massless = request.param
    return PlanarModel(load_robot(name).with_foot_massless(massless))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)


def random_state(model: PlanarModel, rng: np.random.Generator, lock_xf: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A random configuration and velocity (angles in [-pi, pi], rates in [-2, 2] rad/s)."""
    q = np.concatenate([[rng.uniform(-0.1, 0.1)], rng.uniform(-np.pi, np.pi, model.nv - 1)])
    v = rng.uniform(-2.0, 2.0, model.nv)
    if lock_xf:
        v[0] = 0.0
    return q, v


def random_torque(model: PlanarModel, rng: np.random.Generator) -> np.ndarray:
    tau = np.zeros(model.nv)
    tau[NB:] = rng.uniform(-5.0, 5.0, model.n_joints)
    return tau


def default_sigint() -> None:
    """``preexec_fn`` for a child that must see Ctrl-C as a terminal's foreground job does.

    A shell that starts the test run in the background (``pytest &``, some CI
    runners) leaves SIGINT ignored, and an ignored SIGINT is inherited through
    exec: Python then installs no KeyboardInterrupt handler in the child.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def page():
    """A headless Chromium page (tests/browser.py), closed after the test."""
    from browser import Page

    p = Page()
    yield p
    p.close()
