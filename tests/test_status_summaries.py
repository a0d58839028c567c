"""The outcome enum that code decides on, and the two stage summaries as typed records."""

import json

import pytest

from sgpg.contract.status import Outcome, failed_at, stopped_after
from sgpg.contract.summaries import FlightSummary, ReconSummary
from sgpg.errors import InputError


@pytest.mark.parametrize("text, outcome, ok", [
    ("ok", Outcome.OK, True), (stopped_after("plan"), Outcome.STOPPED_EARLY, True),
    ("crashed", Outcome.CRASHED, False),
    ("aerial triangulation failed (3 of 90 images registered)", Outcome.TRIANGULATION_FAILED, False),
    ("no dense points", Outcome.NO_DENSE_MODEL, False), ("no dense model", Outcome.NO_DENSE_MODEL, False),
    (failed_at("fly", "boom"), Outcome.STAGE_FAILED, False), ("okay-ish", Outcome.UNKNOWN, False),
    ("", Outcome.UNKNOWN, False), (None, Outcome.UNKNOWN, False)])
def test_status_texts_classify_once(text, outcome, ok):
    assert Outcome.of(text) is outcome and Outcome.of(text).ok is ok


def _flight(**kw):
    base = dict(status="ok", captures=3, planned=3, flight_time_s=40.0, energy_j=9e3, max_tracking_error_m=0.02,
                mean_tracking_error_m=0.01, real_time_factor=5.0, render_fps=2.0)
    return FlightSummary(**(base | kw))


def test_flight_summary_round_trips_and_refuses_a_damaged_file(tmp_path):
    p = tmp_path / "summary.json"
    _flight(sorties=[{"sortie": 1, "energy_j": 9e3}]).write(p)
    back = FlightSummary.read(p)
    assert back == _flight(sorties=[{"sortie": 1, "energy_j": 9e3}]) and back.outcome is Outcome.OK
    doc = json.loads(p.read_text())
    del doc["captures"]
    p.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="captures"):
        FlightSummary.read(p)
    p.write_text(json.dumps(doc | {"captures": -1}))
    with pytest.raises(InputError, match="below 0"):
        FlightSummary.read(p)


def test_recon_summary_round_trips_with_its_extras(tmp_path):
    p = tmp_path / "summary.json"
    s = ReconSummary(status="ok", sfm={"n_images": 5, "n_registered": 4}, dense={"status": "ok", "n_points": 10},
                     seconds=3.0, extra={"note": "kept"})
    s.write(p)
    back = ReconSummary.read(p)
    assert back == s and back.n_registered == 4 and back.outcome is Outcome.OK
    p.write_text(json.dumps({"status": "ok", "sfm": {"n_images": 5}}))
    with pytest.raises(InputError, match="n_registered"):
        ReconSummary.read(p)
