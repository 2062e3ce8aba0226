"""One initial guess tried by a solve: what Ipopt returned from it and its re-simulation."""

from __future__ import annotations

from dataclasses import dataclass

from rollerblader_ocp.ocp.transcription import NlpResult
from rollerblader_ocp.ocp.verify import Verification


@dataclass(frozen=True, eq=False)
class Attempt:
    """One initial guess tried: what Ipopt returned from it and how its re-simulation fared."""

    guess: str
    result: NlpResult
    verification: Verification | None

    @property
    def verified(self) -> bool:
        """The re-simulation of this attempt reaches the target."""
        return self.verification is not None and self.verification.verified

    def as_dict(self) -> dict:
        """Plain dictionary for JSON."""
        r = self.result
        return {"guess": self.guess, "status": r.status, "success": r.success, "cost": r.cost,
                "iterations": r.iterations, "wall_time_s": r.wall_time_s,
                "verified": self.verified}


__all__ = ["Attempt"]
