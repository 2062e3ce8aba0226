"""Warm starts: a saved optimum as the initial guess of a new solve.

A guess ``"result:<dir>"`` takes a saved result's nodes and inputs (a
:class:`~rollerblader_ocp.ocp.solution.MotionRecord`), resampled onto the new grid when the
number of intervals or the horizon differ, and, when the NLP is the same one, the saved
primal-dual point (``warm_start.json``) so that Ipopt restarts at the optimum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rollerblader_ocp.core.errors import InputError
from rollerblader_ocp.ocp.control_model import ControlModel
from rollerblader_ocp.ocp.solution import MotionRecord
from rollerblader_ocp.ocp.transcription import NlpResult


@dataclass(frozen=True, eq=False)
class WarmStart:
    """A saved solve: its motion, and its primal-dual point when it was saved.

    Attributes
    ----------
    record : MotionRecord
        Nodes and inputs of the saved optimum.
    point : dict or None
        ``{"w", "lam_x", "lam_g"}`` arrays of the saved NLP, or None.
    """

    record: MotionRecord
    point: dict | None = None

    def nodes(self, model: ControlModel, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``X0`` (len(t), nx) and ``U0`` (len(t) - 1, nu) on the grid ``t``.

        Notes
        -----
        The saved horizon is scaled onto the new one (``s = t / T``); ``q`` and ``qdot`` are
        linear between the saved nodes, and each new interval takes the saved input that
        is active at its midpoint.
        """
        traj = self.record.trajectory
        names = model.full.layout.names
        saved = traj.model.layout.names if traj.model is not None else None
        if traj.q.shape[1] != len(names) or (saved is not None and tuple(saved) != names):
            shown_saved = ", ".join(saved) if saved is not None else f"{traj.q.shape[1]} columns"
            raise InputError(f"the saved result moves q = ({shown_saved}); this problem's robot "
                             f"has q = ({', '.join(names)}): warm-start from a result of the "
                             "same robot")
        s_old = (traj.t - traj.t[0]) / traj.duration
        s_new = (t - t[0]) / (t[-1] - t[0])
        nq = len(names)
        q = np.column_stack([np.interp(s_new, s_old, traj.q[:, k]) for k in range(nq)])
        qdot = np.column_stack([np.interp(s_new, s_old, traj.qdot[:, k]) for k in range(nq)])
        qdot *= traj.duration / (t[-1] - t[0])  # the same path in the new time
        X0 = np.vstack([model.encode_loose(q[k], qdot[k]) for k in range(len(t))])
        mid = 0.5 * (s_new[:-1] + s_new[1:])
        idx = np.clip(np.searchsorted(s_old, mid, side="right") - 1, 0, len(traj.u) - 1)
        return X0, traj.u[idx]

    def primal_dual(self, size: int, constraints: int) -> NlpResult | None:
        """The saved point as an :class:`NlpResult` for ``IpoptNlp.solve(warm=...)``, if it
        belongs to an NLP of this size."""
        p = self.point
        if p is None or len(p["w"]) != size or len(p["lam_g"]) != constraints:
            return None
        empty = np.zeros(0)
        return NlpResult(empty, empty, empty, float("nan"), "", False, 0, 0.0, {},
                         w=np.asarray(p["w"]), lam_x=np.asarray(p["lam_x"]),
                         lam_g=np.asarray(p["lam_g"]))


__all__ = ["WarmStart"]
