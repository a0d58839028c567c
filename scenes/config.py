"""The scene stage's config and its one entry: build a scene folder from a built-in name or an
imported mesh (`build_scene`), or find an existing scene folder (`scene_source`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from scenes.surfaces import PROFILES
from sgpg.contract.paths import SceneFiles
from sgpg.errors import InputError
from sgpg.options import opt
from sgpg.parsing import parse_bbox, parse_origin

UNITS = ("m", "cm", "mm", "km", "ft")


@dataclass(frozen=True)
class SceneConfig:
    source: str = opt("mini", "built-in scene name (see `sgpg scene --list`), a scene folder, or a mesh file to "
                      "import (OBJ/PLY/GLB/STL)", flag="scene", metavar="NAME|DIR|FILE")
    seed: int = opt(0, "seed of the scene generator (textures, trees)", flag="scene-seed", metavar="N")
    area_m2: float | None = opt(None, "campus only: site area, m^2 (1,000..250,000)", flag="area", metavar="M2")
    atlas_px: int = opt(2048, "texture atlas size, px", flag="atlas-px", metavar="PX")
    units: str = opt("m", "units of an imported mesh", flag="units", choices=UNITS)
    size_check: bool = opt(True, "refuse an imported mesh whose size looks like the wrong units",
                           negate="no-size-check", negate_help="accept an imported mesh whose size looks like the "
                                                               "wrong units")
    origin: tuple[float, float, float] | None = opt(None, "geodetic position LAT,LON,H of the local origin, for a "
                                                    "file without a CRS (mission files need one)", flag="origin",
                                                    parse=parse_origin, metavar="LAT,LON,H")
    origin_height: str = opt("ellipsoidal", "what the --origin height is measured from: ellipsoidal (WGS84) or amsl "
                             "(above mean sea level)", flag="origin-height", choices=("ellipsoidal", "amsl"))
    crs: str | None = opt(None, "coordinate reference system of the imported file, e.g. EPSG:2056 (default: the "
                          "CRS a CityJSON file declares)", flag="crs", metavar="EPSG:N")
    bbox: tuple[float, float, float, float] | None = opt(None, "cut XMIN,YMIN,XMAX,YMAX (the file's coordinates) out "
                                                         "of a large file", flag="bbox", parse=parse_bbox,
                                                         metavar="XMIN,YMIN,XMAX,YMAX")
    reach_m: float = opt(100.0, "with --bbox: city objects within this distance of the box are imported as "
                         "obstacles (flown around, not planned for or scored); the flight must stay inside the box "
                         "grown by it, m", flag="reach", metavar="M")
    lod: str | None = opt(None, "CityJSON level of detail to import (default: each object's highest)", flag="lod")
    ground_z: float | None = opt(None, "the ground height in the file's coordinates (default: found from the terrain, "
                                 "ground surfaces or building bases)", flag="ground-z", metavar="H")
    terrain_margin_m: float = opt(30.0, "a site without terrain gets one reaching this far beyond its buildings, m")
    surfaces: str = opt("clean", "surface realism of procedural textures: clean (never-repeating noise everywhere, no "
                        "light: idealised), default (plain paint, repeated windows, glass, sun shading and cast "
                        "shadows), hard (more so); own textures are kept (scenes/surfaces.py says what each "
                        "idealises; not yet calibrated, so clean stays the default)", flag="surfaces",
                        choices=tuple(PROFILES))
    paint_contrast: float | None = opt(None, "the noise contrast of painted walls, concrete and metal as a share of "
                                       "clean's (0-1; default: the profile's, 0.3 for default, 0.12 for hard): the "
                                       "knob of the profiles' calibration against the paper (issue 30); not with "
                                       "--surfaces clean", flag="paint-contrast", metavar="X")
    sun: str = opt("2023-05-15T10:30", "date and time of the survey for sun shading and shadows (profiles other than "
                   "clean): ISO 8601; without a UTC offset, local mean solar time at the scene's origin (default: a "
                   "mid-morning in May, an assumed survey slot)", flag="sun", metavar="ISO")
    retexture: bool = opt(False, "texture an imported mesh procedurally even where it has its own textures",
                          flag="retexture")

    def __post_init__(self):
        if not 0.0 <= self.reach_m <= 5000.0:
            raise InputError(f"--reach takes 0..5000 m, got {self.reach_m:g}")
        if self.paint_contrast is not None and not 0.0 <= self.paint_contrast <= 1.0:
            raise InputError(f"--paint-contrast takes 0..1 (a share of clean's contrast), got {self.paint_contrast:g}")


def scene_kind(source: str) -> str:
    """'builtin', 'folder' or 'mesh' for a scene source; InputError if it is none of them."""
    from scenes.catalog import SCENES
    from sgpg.site.proxy import SUPPORTED

    p = Path(source)
    if source in SCENES and not p.exists():
        return "builtin"
    if p.is_dir():
        if p.suffix.lower() in SUPPORTED + (".json",) and not SceneFiles(p).scene_json.is_file():
            raise InputError(f"{p} is a directory, not a mesh or CityJSON file")
        if not SceneFiles(p).scene_json.is_file():
            raise InputError(f"{p} is a folder without scene.json (make one with `sgpg scene NAME --out {p}`)")
        return "folder"
    if p.is_file():
        if p.name == SceneFiles(p.parent).scene_json.name:
            raise InputError(f"{p} is the scene file; give its folder {p.parent}")
        if p.suffix.lower() in SUPPORTED or p.suffix.lower() in (".json", ".jsonl"):
            return "mesh"
        raise InputError(f"{p} is neither a scene folder, a CityJSON file nor a mesh file ({', '.join(SUPPORTED)})")
    if "/" in source or "\\" in source or p.suffix:
        raise InputError(f"scene {source} does not exist")
    raise InputError(f"unknown scene {source!r}: neither a built-in scene ({', '.join(SCENES)}) nor an existing "
                     f"folder or file")


def scene_spec(cfg: SceneConfig, name: str | None = None):
    """The SceneSpec of a built-in name or an imported mesh."""
    from scenes.catalog import get_spec

    kind = scene_kind(cfg.source)
    if kind == "mesh":
        from scenes.importer import spec_from_file

        return spec_from_file(Path(cfg.source), cfg, name)
    for field_name in ("crs", "bbox", "lod", "ground_z"):
        if getattr(cfg, field_name) is not None:
            raise InputError(f"--{field_name.replace('_', '-')} applies to imported files, not to built-in scenes")
    if cfg.area_m2 is not None and cfg.source != "campus":
        raise InputError("--area applies to the campus scene only")
    spec = get_spec(cfg.source, cfg.seed, **({"area_m2": cfg.area_m2} if cfg.area_m2 is not None else {}))
    if cfg.origin is not None:
        spec.origin = cfg.origin
        spec.import_info["height_reference"] = f"{cfg.origin_height}: as given with --origin"
    return spec


def build_scene(cfg: SceneConfig, out: Path, overwrite: bool = False, progress=None):
    """Write the scene folder `out` (atomically) from a built-in name or a mesh file."""
    from scenes.build import write_scene

    return write_scene(scene_spec(cfg), Path(out), overwrite=overwrite, progress=progress, atlas_px=cfg.atlas_px,
                       surfaces=cfg.surfaces, sun_time=cfg.sun, paint_contrast=cfg.paint_contrast)
