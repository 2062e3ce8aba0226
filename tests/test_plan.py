"""The plan command (rollerblader_ocp.app.plan): committed plans checked from their files, and
one plan solved end to end (slow)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from rollerblader_ocp.cli import main
from rollerblader_ocp.core.se2 import compose

ROOT = Path(__file__).resolve().parent.parent
PLANS = sorted((ROOT / "results" / "plans").glob("*/plan.json"))


def _fine_positions(result: Path) -> np.ndarray:
    with open(result / "trajectory_fine.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return np.array([[float(r["x"]), float(r["y"])] for r in rows])


@pytest.mark.parametrize("path", PLANS, ids=[p.parent.name for p in PLANS])
def test_a_committed_plan_chains_its_primitives_to_the_goal_and_its_refinement_verifies(path):
    plan = json.loads(path.read_text())
    q = plan["query"]
    pose = tuple(q["start"])
    for p in plan["primitives"]:  # g_{k+1} = g_k d_k, recomputed here
        np.testing.assert_allclose(p["pose"], pose, atol=1e-9)
        pose = compose(pose, (p["dx"], p["dy"], p["dtheta"]))
    gap = math.hypot(pose[0] - q["goal"][0], pose[1] - q["goal"][1])
    turn = abs(math.remainder(pose[2] - q["goal"][2], 2 * math.pi))
    assert gap <= q["tolerance"][0] and turn <= q["tolerance"][1]
    assert plan["composed"]["effort"] == pytest.approx(sum(p["effort"] for p in
                                                           plan["primitives"]), rel=1e-12)
    refined = plan["refined"]
    assert refined["verified"] and plan["ok"]
    assert refined["effort"] <= plan["composed"]["effort"]
    assert refined["final_pose_error"] <= 1e-4
    body = [d for d in plan["keep_out"] if d["body"] in ("body", "platform", "all")]
    for which in ("composed", "refined"):  # the body origin's re-simulated path clears them
        xy = _fine_positions(path.parent / which)
        for d in body:
            clearance = np.min(np.hypot(xy[:, 0] - d["center"][0], xy[:, 1] - d["center"][1]))
            assert clearance - d["radius"] >= -1e-3, (which, d)


LIBRARY = """
description = "a coarse test library"
base = "snakeboard_forward"
symmetries = ["mirror", "reversal"]
[set]
"ocp.intervals" = 20
"guess.candidates" = ["wave"]
[[primitive]]
name = "stride"
set = { "end.dx" = 0.5 }
[[primitive]]
name = "arc"
set = { "end.dx" = 0.4, "end.dy" = 0.1, "end.dtheta" = 0.5 }
"""


@pytest.mark.slow
def test_a_plan_is_searched_composed_refined_and_redrawn_end_to_end(tmp_path, capsys,
                                                                     monkeypatch):
    monkeypatch.chdir(tmp_path)  # the library's results go to results/libraries/lib here
    (tmp_path / "lib.toml").write_text(LIBRARY)
    plan = tmp_path / "p.toml"
    plan.write_text(f'library = "{tmp_path / "lib.toml"}"\n[goal]\nx = 1.0\ny = 0.2\n'
                    "theta = 0.0\n[[keep_out]]\ncenter = [0.5, -0.15]\nradius = 0.1\n")
    assert main(["library", str(tmp_path / "lib.toml")]) == 0
    assert (tmp_path / "results" / "libraries" / "lib" / "library.json").is_file()
    assert main(["plan", str(plan), "--out", str(tmp_path / "plan"), "--no-animation"]) == 0
    summary = json.loads((tmp_path / "plan" / "plan.json").read_text())
    assert summary["ok"] and summary["refined"]["effort"] <= summary["composed"]["effort"]
    assert main(["plot", str(tmp_path / "plan"), "--no-animation"]) == 0
    assert "plan.png" in capsys.readouterr().out
