"""What a flight leaves behind: telemetry rows, photographs and their capture records, and the files
(flight/images/NNNN.png, captures.json, telemetry.csv, summary.json)."""

from __future__ import annotations

import csv
import errno
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np

from sgpg.contract.paths import FlightFiles
from sgpg.contract.records import CaptureRecord, write_captures
from sgpg.geometry.orientation import decompose

TELEMETRY_COLUMNS = ["t_s", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "w0", "w1", "w2", "w3",
                     "power_w", "energy_j", "phase"]


def write_image(path: Path, bgr: np.ndarray) -> None:
    """Write a photograph and read it back: a write the disk did not take (full, read-only, failing) is an
    OSError naming the file (its errno from the operating system: ENOSPC for a full disk), never a flight
    recorded complete without its images. Encoded in memory and written by Python, so that no C library
    prints its own error lines; the file's bytes are compared with the encoded ones (stricter than decoding it
    again, and at 4864 x 3648 0.4 s cheaper)."""
    ok, png = cv2.imencode(".png", bgr)
    if not ok:
        raise ValueError(f"the photograph {path} could not be encoded as PNG")
    data = png.tobytes()
    try:
        with open(path, "wb") as f:
            f.write(data)
        with open(path, "rb") as f:
            back = f.read()
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from exc
    if back != data:
        raise OSError(errno.EIO, "the photograph written does not read back", str(path))


def _write_rgb(path: Path, rgb: np.ndarray) -> None:
    write_image(path, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))


class Recorder:
    """Photographs are encoded and written by one thread beside the flight (OpenCV's PNG encoder releases the
    GIL; at 4864 x 3648 it takes 1.3 s a frame), at most IN_FLIGHT frames behind it; a write that fails fails
    the next photograph or the tables, so no flight is recorded complete without its images."""

    IN_FLIGHT = 2

    def __init__(self, flight_dir: Path, telemetry_hz: float, write_depth: bool = False):
        self.dir = Path(flight_dir)
        self.files = FlightFiles(self.dir)
        self.files.images.mkdir(parents=True, exist_ok=True)
        if write_depth:
            self.files.depth_debug.mkdir(exist_ok=True)
        self.period = 1.0 / telemetry_hz
        self.next_t = 0.0
        self.rows: list[list] = []
        self.captures: list[CaptureRecord] = []
        self.track_err: list[float] = []
        self._writer: ThreadPoolExecutor | None = None
        self._pending: list[Future] = []

    def _wait(self, keep: int) -> None:
        """Wait until at most `keep` photographs are still being written; raises the first write's error."""
        while len(self._pending) > keep:
            self._pending.pop(0).result()

    def flush(self) -> None:
        """Every photograph on disk (or the first failed write's error raised); the writer thread ends."""
        try:
            self._wait(0)
        finally:
            if self._writer is not None:
                self._writer.shutdown(wait=True)
                self._writer, self._pending = None, []

    def on_step(self, physics, pos: np.ndarray, vel: np.ndarray, power: float) -> None:
        """Telemetry at `telemetry_hz` (called by the physics loop after every step)."""
        if physics.t < self.next_t:
            return
        self.next_t += self.period
        w = physics.world
        quat = w.p.getBasePositionAndOrientation(physics.vehicle.body, physicsClientId=w.cid)[1]
        roll, pitch, yaw = w.p.getEulerFromQuaternion(quat)
        self.rows.append([physics.t, *pos, *vel, roll, pitch, yaw, *physics.vehicle.w, power, physics.energy,
                          physics.phase])

    def photo(self, rgb: np.ndarray | None, depth: np.ndarray | None, vp, centre: np.ndarray, R_wc: np.ndarray,
              noise: np.ndarray, t_s: float, energy_j: float, settled: bool, timing: dict | None = None) -> None:
        """Save one photograph (rgb (h, w, 3) uint8; None: its pose only, image "") and its capture record."""
        k = len(self.captures)
        name = FlightFiles.image_name(k) if rgb is not None else ""
        if rgb is not None:
            self._wait(self.IN_FLIGHT - 1)
            if self._writer is None:
                self._writer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="photo-writer")
            self._pending.append(self._writer.submit(_write_rgb, self.dir / name, rgb))
        if depth is not None:
            np.save(self.files.depth_file(k), depth.astype(np.float32))
        cfw = np.concatenate([R_wc.T, (-R_wc.T @ centre)[:, None]], axis=1)
        yaw, pitch, roll = decompose(R_wc)
        err = float(np.linalg.norm(centre - np.asarray(vp.position)))
        self.track_err.append(err)
        self.captures.append(CaptureRecord(
            image=name, viewpoint_id=vp.id, position_commanded=vp.position, position_actual=centre,
            position_reported=centre + noise, cam_from_world=cfw, yaw_deg=float(np.degrees(yaw)),
            pitch_deg=float(np.degrees(pitch)), t_s=t_s, energy_j=energy_j,
            extra={"roll_deg": float(np.degrees(roll)), "yaw_commanded_deg": vp.yaw_deg,
                   "pitch_commanded_deg": vp.pitch_deg, "settled": settled, "position_error_m": err} | (timing or {})))

    def write(self, summary) -> None:
        """captures.json, telemetry.csv and summary.json (the summary last: it marks a complete flight)."""
        self.write_tables()
        summary.write(self.files.summary)

    def write_tables(self) -> None:
        """captures.json and telemetry.csv (after every photograph is on disk)."""
        self.flush()
        write_captures(self.files.captures_json, self.captures)
        with open(self.files.telemetry_csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(TELEMETRY_COLUMNS)
            for row in self.rows:
                w.writerow([f"{v:.5f}" if isinstance(v, float) else v for v in row])
