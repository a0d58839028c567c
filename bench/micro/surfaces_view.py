"""The surface profiles seen: town (seed 0) built with each profile and photographed from two views by the
simulator's renderer (sim camera, no image effects), with the SIFT keypoints OpenCV finds in each photograph and
the scene's build time.

    python -m bench.micro.surfaces_view

Writes bench/results/surfaces_view.json and docs/surfaces.jpg (rows: clean, default, hard).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from bench.common import ROOT, write
from scenes.surfaces import PROFILES

VIEWS = {"oblique from the south-west": ((-60.0, -60.0, 50.0), (0.0, 0.0, 5.0)),
         "low, along the river": ((40.0, 20.0, 12.0), (0.0, 0.0, 5.0))}
PICTURE = ROOT / "docs" / "surfaces.jpg"


def look_at(eye, target) -> np.ndarray:
    """(3, 4) OpenCV cam_from_world looking from eye at target, image x to the right of the horizon."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(z, x), z])
    return np.c_[R, -R @ eye]


def main() -> None:
    from scenes.build import write_scene
    from scenes.catalog import get_spec
    from sgpg.contract.records import SceneRecord
    from sgpg.geometry.camera import get_camera
    from sim.camera import render
    from sim.world import World

    cam, sift = get_camera("p4rtk_sim"), cv2.SIFT_create()
    rows, strips = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for name in PROFILES:
            t = time.perf_counter()
            write_scene(get_spec("town", 0), Path(tmp) / name, surfaces=name)
            built = time.perf_counter() - t
            world = World(Path(tmp) / name, collision=False)
            images = [render(world, cam, look_at(*v)) for v in VIEWS.values()]
            world.close()
            keys = [len(sift.detect(cv2.cvtColor(i, cv2.COLOR_RGB2GRAY), None)) for i in images]
            surfaces = SceneRecord.from_folder(Path(tmp) / name).raw["surfaces"]
            rows.append({"profile": name, "build_s": built, "sift_keypoints": dict(zip(VIEWS, keys)),
                         "surfaces": surfaces})
            strips.append(np.hstack([cv2.resize(i, (cam.width // 2, cam.height // 2), interpolation=cv2.INTER_AREA)
                                     for i in images]))
            print(rows[-1], flush=True)
    cv2.imwrite(str(PICTURE), cv2.cvtColor(np.vstack(strips), cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 85])
    write("surfaces_view", {"camera": cam.name, "views": {k: {"eye": e, "target": t} for k, (e, t) in VIEWS.items()},
                            "rows": rows, "picture": str(PICTURE.relative_to(ROOT))})


def summary_rows(load) -> list[tuple[str, str, str, str, str]]:
    r = load("surfaces_view")
    if not r:
        return []
    cells = "; ".join(f"{x['profile']} " + " / ".join(str(k) for k in x["sift_keypoints"].values())
                      + f" (built in {x['build_s']:.0f} s)" for x in r["rows"])
    return [("surfaces_view", "town seen through each surface profile: SIFT keypoints in two photographs "
             "(docs/surfaces.jpg)", "-", cells, "-")]


if __name__ == "__main__":
    main()
