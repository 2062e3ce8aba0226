"""Shared fixtures: the symbolic models are built once per session."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from rollerblader_ocp.model import ReducedModel
from rollerblader_ocp.model.reduced import R_NAMES
from rollerblader_ocp.motion.gait import Channel, Gait
from rollerblader_ocp.paper.oracle import FullModel

PHASE_D = 3 * math.pi / 2


def paper_gait(kind: str) -> Gait:
    """The paper's forward ("forward") or rotary ("rotary") gait, Section V."""
    d = Channel(0.125, 0.025, 1.0, PHASE_D)
    g1 = Channel(0.0, -0.8 if kind == "forward" else 0.8, 1.0, 0.0)
    return Gait(R_NAMES, (g1, d, Channel(0.0, 0.8, 1.0, 0.0), d))


@pytest.fixture(scope="session", autouse=True)
def _virtual_machine(tmp_path_factory):
    """Every test evaluates in CasADi's virtual machine, with a cache of its own: compiling
    the rollerblader's NLP takes minutes, and the user's cache is not the tests' business.
    The tests of :mod:`rollerblader_ocp.ocp.compiled` ask for compilation explicitly."""
    from rollerblader_ocp.files.cache import CACHE_ENV
    from rollerblader_ocp.ocp.compiled import COMPILE_ENV

    saved = {k: os.environ.get(k) for k in (CACHE_ENV, COMPILE_ENV)}
    os.environ[CACHE_ENV] = str(tmp_path_factory.mktemp("cache"))
    os.environ[COMPILE_ENV] = "never"
    yield
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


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
    from rollerblader_ocp.paper.parameters import Parameters

    return FullModel(Parameters(c_roll=C_ROLL))


@pytest.fixture(scope="session")
def reduced_roll(full_roll) -> ReducedModel:
    return ReducedModel(full_roll)


def three_skate_text() -> str:
    """A robot file: a body on three radial revolute legs 120 degrees apart, each with a
    skate rolling outwards along it (three constraints fixing the body's velocity)."""
    legs = "".join(f"""
[[links]]
name = "leg{k}"
joint = "revolute"
coordinate = "a{k}"
input = "tau{k}"
anchor = [{0.3 * math.cos(2 * math.pi * k / 3):.12f}, {0.3 * math.sin(2 * math.pi * k / 3):.12f}]
direction = [{math.cos(2 * math.pi * k / 3):.12f}, {math.sin(2 * math.pi * k / 3):.12f}]
inertia = 0.05
[[contacts]]
name = "skate{k}"
parent = "leg{k}"
point = [0.1, 0.0]
direction = [1.0, 0.0]
""" for k in range(3))
    return "[body]\nmass = 3.0\ninertia = 0.2\n" + legs
