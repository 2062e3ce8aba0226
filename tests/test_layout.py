"""Layouts, SE(2) helpers and the error taxonomy."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rollerblader_ocp.core import se2
from rollerblader_ocp.core.errors import (
    ComputationError,
    InputError,
    Interrupted,
    shown,
)
from rollerblader_ocp.core.layout import FULL_STATE, QDOT, REDUCED_STATE, Layout, Q, U
from rollerblader_ocp.paper.oracle import SLAVED_INDEX


def test_layout_groups_match_the_model(full):
    # the slaved velocities are exactly the columns where W has its +-1 (eq. 6-7)
    W = np.asarray(full.constraint_forms(np.r_[0.1, 0.2, 0.3, 0.4, 0.12, -0.2, 0.11]))
    np.testing.assert_allclose(np.abs(W[:, Q.index("slaved")]), np.eye(2), atol=1e-15)
    assert tuple(Q.index("slaved")) == SLAVED_INDEX
    assert QDOT.names[4] == "d1dot" and U.group_names("tau") == ("tau_gamma1", "tau_gamma2")
    assert FULL_STATE.index("v") == list(range(7, 12)) and len(FULL_STATE) == 12
    assert REDUCED_STATE.group_names("rdot") == ("gamma1dot", "d1dot", "gamma2dot", "d2dot")
    z = np.arange(12.0)
    np.testing.assert_array_equal(REDUCED_STATE.take(z, "p"), [11.0])


def test_layout_validation():
    with pytest.raises(InputError, match="repeat"):
        Layout(("a", "a"))
    with pytest.raises(InputError, match="indexes outside"):
        Layout(("a",), {"g": (1,)})
    with pytest.raises(KeyError):
        Q.index("nope")


def test_se2_maps_are_inverse_and_match_casadi(rng):
    g = rng.normal(size=(6, 3))
    xi = rng.normal(size=(6, 3))
    gdot = se2.world_velocity(g, xi)
    np.testing.assert_allclose(se2.body_velocity(g, gdot), xi, atol=1e-15)
    for k in range(6):
        R = np.asarray(se2.body_to_world(ca.DM(g[k, 2])))
        np.testing.assert_allclose(R @ xi[k], gdot[k], atol=1e-15)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
    # composing a displacement: a quarter turn maps body x onto world y
    assert se2.compose((1.0, 2.0, np.pi / 2), (1.0, 0.0, 0.5)) == pytest.approx(
        (1.0, 3.0, np.pi / 2 + 0.5), abs=1e-15)


def test_error_taxonomy():
    assert issubclass(InputError, ValueError) and issubclass(ComputationError, RuntimeError)
    assert InputError.exit_code == 2 and ComputationError.exit_code == 1
    assert Interrupted(15).exit_code == 143 and Interrupted(2).exit_code == 130
    text = shown("x" * 10**6)
    assert len(text) < 120 and "1000002 characters" in text
    assert shown(1.5) == "1.5"
