"""The stages' own summaries as typed records: flight/summary.json (`FlightSummary`, written by sim/) and
recon/summary.json (`ReconSummary`, written by the reconstruction stage). Built by keyword; reading
checks the keys that other stages and the report use and refuses a damaged file in one line naming it.
Unknown keys are carried along."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from sgpg.contract.files import dumps
from sgpg.contract.records import read_json_file, write_text_atomic
from sgpg.contract.status import Outcome
from sgpg.contract.validate import Doc


@dataclass
class FlightSummary:
    status: str                                    # "ok" or "crashed"
    captures: int
    planned: int
    flight_time_s: float
    energy_j: float
    max_tracking_error_m: float
    mean_tracking_error_m: float
    real_time_factor: float                        # wall-clock: for people, never hashed into a decision
    render_fps: float                              # wall-clock, likewise
    crash_location: list | None = None
    not_settled: int = 0
    planned_flight_time_s: float | None = None     # the planner's Eq. 6 estimate
    planned_energy_j: float | None = None
    time_ratio_sim_to_plan: float | None = None
    energy_ratio_sim_to_plan: float | None = None
    captures_format: int = 1
    sorties: list = field(default_factory=list)    # per battery: energy and time drawn, planned, share left
    lens: dict | None = None                       # the photographs' true lens (sim.lens), None: the plan's pinhole

    @property
    def outcome(self) -> Outcome:
        return Outcome.of(self.status)

    @staticmethod
    def from_dict(obj, where: str = "flight/summary.json") -> "FlightSummary":
        d = Doc(obj, where)
        d.str("status"), d.int("captures", 0), d.int("planned", 0)
        for k in ("flight_time_s", "energy_j", "max_tracking_error_m", "mean_tracking_error_m"):
            d.num(k, 0.0)
        known = {f.name for f in fields(FlightSummary)}
        return FlightSummary(**{k: v for k, v in obj.items() if k in known})

    @staticmethod
    def read(path: Path) -> "FlightSummary":
        return FlightSummary.from_dict(read_json_file(path), str(path))

    def write(self, path: Path) -> None:
        write_text_atomic(path, dumps(asdict(self)))


@dataclass
class ReconSummary:
    status: str                                    # "ok", the SfM failure or the dense stage's
    sfm: dict                                      # eval.reconstruction.sfm.SfMResult: n_images, n_registered, ...
    dense: dict | None = None                      # eval.reconstruction.dense.DenseResult, when SfM succeeded
    seconds: float | None = None                   # wall-clock
    extra: dict = field(default_factory=dict)

    @property
    def outcome(self) -> Outcome:
        return Outcome.of(self.status)

    @property
    def n_registered(self) -> int:
        return int(self.sfm.get("n_registered", 0))

    @staticmethod
    def from_dict(obj, where: str = "recon/summary.json") -> "ReconSummary":
        d = Doc(obj, where)
        sfm = d.sub("sfm")
        sfm.int("n_images", 0), sfm.int("n_registered", 0)
        dense = d.sub("dense", optional=True)
        if dense is not None:
            dense.str("status"), dense.int("n_points", 0)
        rest = {k: v for k, v in obj.items() if k not in ("status", "sfm", "dense", "seconds")}
        return ReconSummary(d.str("status"), obj["sfm"], obj.get("dense"), d.num("seconds", 0.0, optional=True), rest)

    @staticmethod
    def read(path: Path) -> "ReconSummary":
        return ReconSummary.from_dict(read_json_file(path), str(path))

    def to_dict(self) -> dict:
        out = {"sfm": self.sfm, "status": self.status}
        if self.dense is not None:
            out["dense"] = self.dense
        if self.seconds is not None:
            out["seconds"] = self.seconds
        return out | self.extra

    def write(self, path: Path) -> None:
        write_text_atomic(path, dumps(self.to_dict()))
