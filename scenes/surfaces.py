"""Surface realism profiles of procedurally textured scenes, and the sun that lights them.

`clean` is the matcher's friend: every surface carries never-repeating value noise at full contrast and no
light varies over the scene (the idealisation the harness had before profiles). `default` and `hard` move
toward what real sites show and what defeats feature matching there:

- painted walls, concrete and sheet metal are nearly uniform (their noise contrast scaled down);
- the windows of a facade repeat module by module (the same texels in every window), and their glass is a
  smooth reflection of the sky instead of texture (`hard`: the whole facade repeats);
- the sun lights every surface by its angle (Lambert) and the scene casts shadows, from the date, time and
  place of the survey; shadowed texture keeps only the sky's share of the light, so its contrast drops
  toward the sensor's noise.

Idealised, and said so: lighting is baked into the textures, so glass does not change with the view, shadows
do not move over a long flight and vegetation does not sway; the sky is uniform (its light on a surface is
proportional to the sky it sees, (1 + n_z) / 2), the ground reflects a fixed share onto walls and nothing else
is inter-reflected. The renderer's own fixed light (pybullet's OpenGL shading: 0.64-1.0 of the texture by a
face's direction) is neutralised for sunlit parts by upward normals (scenes.atlas.UP_NORMAL) to within
0.92-1.0, a view-dependent term of its shader; `clean` parts keep it, as before. Imported meshes that keep
their own textures are left as they are (a photogrammetric texture already carries its day's light) but do
cast shadows on the procedural surfaces. The flight's surroundings beyond the site (sim.surroundings) stay
clean and unlit. The profiles' numbers are assumptions until calibrated against the
paper's failures (issue 30); until then scenes are built `clean` unless asked.
"""

from __future__ import annotations

import datetime as dt
import logging
from dataclasses import dataclass

import numpy as np

from sgpg.errors import InputError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SurfaceProfile:
    name: str
    paint_contrast: float = 1.0     # scale of the noise contrast of painted and plain finishes (Material.finish "paint")
    ground_contrast: float = 1.0    # the same for asphalt and paving (finish "ground")
    module_windows: bool = False    # the windows and their frames repeat module by module; glass reflects the sky
    periodic_facades: bool = False  # the whole facade repeats module by module
    sunlit: bool = False            # Lambert shading and cast shadows from the sun
    ambient: float = 1.0            # the sky's share of the light on a sunlit horizontal surface (shadows get this)

    @property
    def clean(self) -> bool:
        return self == PROFILES["clean"]


# Shadow brightness: under a clear sky the diffuse share of global horizontal irradiance is about 10-20% with
# the sun high (hazy or broken cloud 30-50%); `default` takes a slightly hazy sky, `hard` a clear one.
PROFILES = {
    "clean": SurfaceProfile("clean"),
    "default": SurfaceProfile("default", paint_contrast=0.3, ground_contrast=0.6, module_windows=True,
                              sunlit=True, ambient=0.3),
    "hard": SurfaceProfile("hard", paint_contrast=0.12, ground_contrast=0.4, module_windows=True,
                           periodic_facades=True, sunlit=True, ambient=0.15),
}
MIN_SUN_ELEVATION_DEG = 10.0     # below this, shadows run across the whole site: no survey flies then


def get_profile(name: str) -> SurfaceProfile:
    try:
        return PROFILES[name]
    except KeyError:
        raise InputError(f"unknown surface profile {name!r}; choose one of {', '.join(PROFILES)}") from None


def parse_time(text: str, lon_deg: float) -> dt.datetime:
    """An ISO 8601 date and time; without a UTC offset it is local mean solar time at longitude lon_deg."""
    try:
        t = dt.datetime.fromisoformat(text)
    except ValueError:
        raise InputError(f"sun time {text!r} is not an ISO 8601 date and time (e.g. 2023-05-15T10:30)") from None
    if t.tzinfo is None:
        t = (t - dt.timedelta(hours=lon_deg / 15.0)).replace(tzinfo=dt.timezone.utc)
    return t


@dataclass(frozen=True)
class Sun:
    time_utc: str
    elevation_deg: float
    azimuth_deg: float          # clockwise from north

    @property
    def direction(self) -> np.ndarray:
        """Unit vector toward the sun, ENU."""
        e, a = np.radians(self.elevation_deg), np.radians(self.azimuth_deg)
        return np.array([np.sin(a) * np.cos(e), np.cos(a) * np.cos(e), np.sin(e)])

    def describe(self) -> dict:
        return {"time_utc": self.time_utc, "elevation_deg": round(self.elevation_deg, 3),
                "azimuth_deg": round(self.azimuth_deg, 3)}


def sun_at(origin: tuple[float, float, float] | None, when: str) -> Sun:
    """The sun seen from a scene's origin at a time (astral's solar position, refraction included)."""
    from astral import Observer
    from astral.sun import azimuth, elevation

    if origin is None:
        raise InputError("sun shading needs the scene's geodetic origin (--origin LAT,LON,H); or build it "
                         "with --surfaces clean")
    lat, lon, _ = origin
    t = parse_time(when, lon)
    obs = Observer(latitude=lat, longitude=lon)
    sun = Sun(t.astimezone(dt.timezone.utc).isoformat(), float(elevation(obs, t)), float(azimuth(obs, t)))
    if sun.elevation_deg < MIN_SUN_ELEVATION_DEG:
        raise InputError(f"the sun is {sun.elevation_deg:.1f} deg high at {when} at {lat:.4f}, {lon:.4f}: below "
                         f"{MIN_SUN_ELEVATION_DEG:g} deg no survey is flown; choose a time of day (--sun)")
    log.info("sun at %s: elevation %.1f deg, azimuth %.1f deg", sun.time_utc, sun.elevation_deg, sun.azimuth_deg)
    return sun


GROUND_ALBEDO = 0.2      # light the ground throws back on walls (grass, asphalt and paving: about 0.1-0.25)


def light(normals: np.ndarray, shadowed: np.ndarray, sun: Sun, profile: SurfaceProfile,
          sunward: np.ndarray | None = None) -> np.ndarray:
    """Relative light (1: a sunlit horizontal surface) on surfaces of unit normals (n, 3) of which `shadowed`
    (n,) bool see the sun hidden: the sky's share by the sky each sees, the sun's by its angle (of `sunward`,
    the normals turned to the sun's side, where given), and what a sunlit ground reflects onto the part of the
    view it fills."""
    s = sun.direction
    direct = np.clip((normals if sunward is None else sunward) @ s, 0.0, None) * ~shadowed / s[2]
    sky = (1.0 + normals[:, 2]) / 2.0
    ground = GROUND_ALBEDO * (1.0 - normals[:, 2]) / 2.0
    return (profile.ambient * sky + (1.0 - profile.ambient) * direct + ground).astype(np.float32)
