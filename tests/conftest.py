"""Shared fixtures: the symbolic models are built once per session."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rollerblader_ocp.gait import Channel, Gait
from rollerblader_ocp.model import FullModel, ReducedModel

PHASE_D = 3 * math.pi / 2


def paper_gait(kind: str) -> Gait:
    """The paper's forward ("forward") or rotary ("rotary") gait, Section V."""
    d = Channel(0.125, 0.025, 1.0, PHASE_D)
    g1 = Channel(0.0, -0.8 if kind == "forward" else 0.8, 1.0, 0.0)
    return Gait(g1, d, Channel(0.0, 0.8, 1.0, 0.0), d)


@pytest.fixture(scope="session")
def full() -> FullModel:
    return FullModel()


@pytest.fixture(scope="session")
def reduced(full) -> ReducedModel:
    return ReducedModel(full)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


METHOD_KEYS = ("transcription", "intervals", "steps_per_interval", "collocation_degree")


def with_method(**kw) -> dict:
    """``OcpProblem`` keyword arguments with the method settings gathered in a MethodSpec."""
    from rollerblader_ocp.ocp.method import MethodSpec

    method = {k: kw.pop(k) for k in METHOD_KEYS if k in kw}
    return {**kw, "method": MethodSpec(**method)} if method else kw


def random_q(rng, regular: bool = True) -> np.ndarray:
    """A random configuration; with ``regular`` the shape stays off the singular set."""
    q = np.array([
        rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi),
        rng.uniform(0.2, 0.8) * rng.choice([-1, 1]), rng.uniform(0.1, 0.15),
        rng.uniform(0.2, 0.8) * rng.choice([-1, 1]), rng.uniform(0.1, 0.15),
    ])
    if not regular:
        q[3] = q[5] = 0.0
    return q


C_ROLL = 10.0
"""Rolling-resistance coefficient of the friction tests [N s/m] (the periodic problems')."""


@pytest.fixture(scope="session")
def full_roll() -> FullModel:
    from rollerblader_ocp.parameters import Parameters

    return FullModel(Parameters(c_roll=C_ROLL))


@pytest.fixture(scope="session")
def reduced_roll(full_roll) -> ReducedModel:
    return ReducedModel(full_roll)
