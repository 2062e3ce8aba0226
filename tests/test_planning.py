"""Planning by composing primitives: search, composition, symmetries (rollerblader_ocp.planning)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.core.se2 import compose
from rollerblader_ocp.model.mechanics import model_of
from rollerblader_ocp.motion.trajectory import Trajectory
from rollerblader_ocp.planning.composition import Composition
from rollerblader_ocp.planning.primitive import Primitive, primitive_of, swept_points
from rollerblader_ocp.planning.search import Disk, Query, clearance, search
from rollerblader_ocp.robot.registry import load_robot


def _primitive(name: str, d, effort: float, n: int = 11) -> Primitive:
    """A primitive of the snakeboard's sizes whose pose moves linearly to ``d`` (a stand-in
    for the search, which reads only displacements, costs and swept paths)."""
    model = model_of(load_robot("snakeboard"))
    s = np.linspace(0.0, 1.0, n)[:, None]
    q = np.hstack([s * np.asarray(d, dtype=float), np.zeros((n, 3))])
    traj = Trajectory(s.ravel(), q, np.zeros_like(q), np.zeros((n - 1, 3)), model)
    return Primitive(name, traj, swept_points(traj), effort)


FORWARD = _primitive("forward", (0.5, 0.0, 0.0), 1.0)
LEFT = _primitive("left", (0.25, 0.25, math.pi / 2), 2.0)
RIGHT = _primitive("right", (0.25, -0.25, -math.pi / 2), 2.0)
LIBRARY = (FORWARD, LEFT, RIGHT)


def test_a_straight_goal_is_reached_by_strides_at_their_summed_cost():
    result = search(LIBRARY, Query((0.0, 0.0, 0.0), (1.5, 0.0, 0.0), tolerance=(1e-6, 1e-6)))
    assert result.found and result.sequence == (0, 0, 0) and result.cost == 3.0
    np.testing.assert_allclose(result.poses[-1], (1.5, 0.0, 0.0), atol=1e-12)


def test_the_plan_found_is_the_cheapest_sequence_of_up_to_five_primitives():
    goal = (0.5, 0.5, 0.0)  # left then right lands here, at cost 4
    query = Query((0.0, 0.0, 0.0), goal, tolerance=(1e-6, 1e-6))
    result = search(LIBRARY, query)
    best = math.inf
    for length in range(1, 6):  # brute force over every sequence, no lattice
        for seq in itertools.product(range(3), repeat=length):
            pose = (0.0, 0.0, 0.0)
            for i in seq:
                pose = compose(pose, LIBRARY[i].displacement)
            if math.hypot(pose[0] - goal[0], pose[1] - goal[1]) < 1e-6 and \
                    abs(math.remainder(pose[2] - goal[2], 2 * math.pi)) < 1e-6:
                best = min(best, sum(LIBRARY[i].effort for i in seq))
    assert result.found and result.cost == best == 4.0


def test_every_placed_primitive_clears_the_disks_along_its_swept_path():
    disk = Disk((1.0, 0.0), 0.15, ("body", "front_wheels", "back_wheels"))
    result = search(LIBRARY, Query((0.0, 0.0, 0.0), (2.0, 0.0, 0.0), tolerance=(1e-6, 1e-6),
                                   disks=(disk,)))
    assert result.found and result.sequence != (0, 0, 0, 0)  # the straight line is blocked
    plan = Composition(tuple(LIBRARY[i] for i in result.sequence), (0.0, 0.0, 0.0))
    for element in disk.elements:  # independently: every swept point of every primitive
        for path in plan.swept(element):
            assert np.min(np.hypot(path[:, 0] - 1.0, path[:, 1])) >= 0.15
    # the blocked stride itself is refused by the swept check although its ends are clear
    assert clearance(FORWARD, (0.75, 0.0, 0.0), (disk,)) < 0
    assert math.hypot(0.75 - 1.0, 0.0) > 0.15 and math.hypot(1.25 - 1.0, 0.0) > 0.15


def test_an_unreached_goal_reports_the_closest_pose_within_the_budget():
    result = search(LIBRARY, Query((0.0, 0.0, 0.0), (0.1, 0.0, 0.0), tolerance=(0.01, 0.1),
                                   budget=200))
    assert not result.found and result.expanded == 200
    assert math.hypot(result.closest[0] - 0.1, result.closest[1]) <= 0.1 + 1e-9


def test_a_search_without_primitives_or_with_an_unknown_element_is_refused():
    with pytest.raises(InputError, match="no primitives"):
        search((), Query((0, 0, 0), (1, 0, 0)))
    with pytest.raises(InputError, match="'wheels' is not swept"):
        search(LIBRARY, Query((0, 0, 0), (1, 0, 0), disks=(Disk((1, 1), 0.1, ("wheels",)),)))


def test_the_composed_motion_chains_the_primitives_at_their_placed_poses():
    plan = Composition((FORWARD, LEFT, FORWARD), (1.0, 2.0, 0.5))
    traj = plan.trajectory()
    assert traj.n == 3 * 10 + 1 and traj.duration == pytest.approx(3.0)
    end = compose(compose(compose((1.0, 2.0, 0.5), FORWARD.displacement), LEFT.displacement),
                  FORWARD.displacement)
    np.testing.assert_allclose(traj.q[-1, :3], end, atol=1e-12)
    np.testing.assert_allclose(plan.poses[-1], end, atol=1e-12)
    assert plan.effort == 4.0 and traj.u.shape == (30, 3)


def test_a_primitive_that_ends_at_another_shape_is_refused():
    traj = FORWARD.trajectory
    q = traj.q.copy()
    q[-1, 4] = 0.01
    bent = Trajectory(traj.t, q, traj.qdot, traj.u, traj.model)
    with pytest.raises(InputError, match="end shape differs from the library's home shape"):
        primitive_of("bent", bent, bent, 1.0, np.zeros(3))


def test_the_heuristic_is_the_linear_programme_bound_of_distance_and_heading_together():
    """Forward (0.5 m, cost 1), a turn on the spot (pi/2, cost 4) and an arc (0.25, 0.25,
    pi/2; cost 2): to cover D = 1 m and Theta = pi/2 the relaxation takes one arc and
    (1 - |arc|) / 0.5 strides, cost 2 + 2 (1 - 0.25 sqrt 2) = 3.2929; distance alone bounds
    it by 2 and heading alone by 2."""
    from rollerblader_ocp.planning.search import heuristic_vertices

    turn = _primitive("turn", (0.0, 0.0, math.pi / 2), 4.0)
    arc = _primitive("arc", (0.25, 0.25, math.pi / 2), 2.0)
    V = heuristic_vertices((FORWARD, turn, arc), (1.0, 0.0))
    bound = float(np.max(V @ (1.0, math.pi / 2)))
    assert bound == pytest.approx(2.0 + 2.0 * (1.0 - 0.25 * math.sqrt(2.0)), rel=1e-12)
    # admissible: no sequence of up to five primitives covering both costs less
    best = math.inf
    for length in range(1, 6):
        for seq in itertools.product((FORWARD, turn, arc), repeat=length):
            pose = (0.0, 0.0, 0.0)
            for p in seq:
                pose = compose(pose, p.displacement)
            if math.hypot(pose[0], pose[1]) >= 1.0 - 1e-12 and abs(pose[2]) >= math.pi / 2:
                best = min(best, sum(p.effort for p in seq))
    assert bound <= best == 4.0


@pytest.mark.parametrize("kind", ["mirror", "reversal"])
def test_an_image_formed_from_its_recorded_verification_is_the_one_re_simulated(kind):
    """The committed snakeboard arc's image: re-simulated by CVODES (its own verification),
    and formed exactly by the symmetry from the arc's own swept paths: the two agree to the
    re-simulation's accuracy, so a library loaded again need not simulate its images."""
    from pathlib import Path

    from rollerblader_ocp.inputs import problem_file
    from rollerblader_ocp.ocp.control_model import control_model
    from rollerblader_ocp.planning.symmetry import derive
    from rollerblader_ocp.results import directory as results

    root = Path(__file__).resolve().parent.parent / "results" / "libraries" / "snakeboard"
    record = results.read_solution(root / "arc_left")
    arc = primitive_of("arc_left", record.trajectory, record.fine, record.cost, np.zeros(3))
    source = problem_file.resolve("snakeboard_forward", overrides=[
        "end.dx=0.4", "end.dy=0.1", "end.dtheta=0.5"])
    problem, _ = problem_file.load_ocp_problem(source)
    model = control_model("full", arc.trajectory.model.robot)
    simulated = derive(arc, kind, problem, model)
    formed = derive(arc, kind, problem, model, recorded=True)
    assert simulated.verified and simulated.verification.final_pose_error < 1e-4
    np.testing.assert_allclose(formed.primitive.displacement,
                               simulated.primitive.displacement, atol=1e-12)
    for name, path in simulated.primitive.swept.items():
        assert np.max(np.abs(formed.primitive.swept[name] - path)) < 1e-4, name


def test_a_signal_stops_a_long_search():
    """SIGTERM during a search raises Interrupted within 256 expansions (the command then
    exits 143 and writes nothing), instead of running out its budget."""
    import os
    import signal

    from rollerblader_ocp.core import interrupts
    from rollerblader_ocp.core.errors import Interrupted

    query = Query((0.0, 0.0, 0.0), (0.1, 0.0, 0.0), tolerance=(0.01, 0.1), budget=10**6)
    with pytest.raises(Interrupted), interrupts.trapped():
        os.kill(os.getpid(), signal.SIGTERM)
        search(LIBRARY, query)
