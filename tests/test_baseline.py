"""Baselines of described robots (issue 21): the steady cycle of a driven gait and its effort
by two independent routes, for a robot other than the paper's."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.inputs import problem_file as rio
from rollerblader_ocp.ocp.baseline import gait_inputs, steady_cycle


@pytest.fixture(scope="module")
def drive():
    return rio.load_simulation(rio.resolve("snakeboard_drive"))


def test_the_snakeboards_gait_effort_agrees_by_two_routes(drive):
    # inverse dynamics of the full model with the shape prescribed against eq. (17) of the
    # reduced model: independent derivations of the torques that drive the gait
    rolling = replace(drive, robot=drive.robot.with_parameters({"c_roll": 2.0}))
    cycle = steady_cycle(rolling, 1.0, weights=(1.0, 1.0, 1.0))
    assert cycle.periodicity < 1e-8
    assert cycle.effort > 0.0
    assert cycle.effort_reduced == pytest.approx(cycle.effort, rel=1e-9)
    assert cycle.effort_refined == pytest.approx(cycle.effort, rel=1e-6)
    assert cycle.stride[0] > 0.1  # the drive gait moves the board forward


def test_gait_inputs_by_both_routes_agree_at_every_instant(drive):
    t = np.linspace(0.013, 0.987, 11)
    full, reduced = gait_inputs(drive, t, "full"), gait_inputs(drive, t, "reduced")
    assert full.shape == (11, 3)
    np.testing.assert_allclose(reduced, full, rtol=1e-9, atol=1e-9 * np.max(np.abs(full)))


def test_inverse_dynamics_needs_the_reduced_route_and_every_joint_actuated():
    trailer = rio.load_simulation(rio.resolve("trailer_stroke"))  # a passive hitch
    with pytest.raises(InputError, match="every joint of robot 'trailer' actuated"):
        gait_inputs(trailer, np.array([0.5]))
