"""What became of a stage or a run: one enum that code decides on, beside the status text the files carry.

The files keep their `status` text (metrics.json, flight/summary.json and recon/summary.json: "ok", or
the reason, e.g. "aerial triangulation failed (3 of 90 images registered)"), which people read; code
never tests that text itself but classifies it once with `Outcome.of`.
"""

from __future__ import annotations

from enum import Enum


class Outcome(Enum):
    OK = "ok"
    STOPPED_EARLY = "stopped early"                       # asked to stop before evaluation (a sweep --until)
    CRASHED = "crashed"                                   # the flight touched the scene
    TRIANGULATION_FAILED = "aerial triangulation failed"  # SfM registered too few images or could not align
    NO_DENSE_MODEL = "no dense model"                     # the sparse model stands, stereo gave nothing
    STAGE_FAILED = "failed"                               # a stage raised: "failed at <stage>: <reason>"
    UNKNOWN = "unknown"                                   # a status text this version does not know

    @property
    def ok(self) -> bool:
        """The result stands (all stages ran, or the ones asked for)."""
        return self in (Outcome.OK, Outcome.STOPPED_EARLY)

    @staticmethod
    def of(status: str | None) -> "Outcome":
        """The outcome a status text says."""
        text = str(status or "")
        if text == "ok":
            return Outcome.OK
        if text.startswith("ok (until "):
            return Outcome.STOPPED_EARLY
        for outcome, prefix in ((Outcome.CRASHED, "crashed"), (Outcome.TRIANGULATION_FAILED, "aerial triangulation"),
                                (Outcome.NO_DENSE_MODEL, "no dense"), (Outcome.STAGE_FAILED, "failed")):
            if text.startswith(prefix):
                return outcome
        return Outcome.UNKNOWN


def stopped_after(stage: str) -> str:
    """The status text of a run asked to stop after `stage`."""
    return f"ok (until {stage})"


def failed_at(stage: str, reason: str) -> str:
    """The status text of a run whose `stage` raised."""
    return f"failed at {stage}: {reason}"
