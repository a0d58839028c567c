"""SGP-G: geometric primitive-guided UAV photography planning (Zhou et al., Remote Sensing 2023).

`import sgpg` stays light: heavy dependencies (open3d, shapely, trimesh) are imported by the
modules that use them.
"""

__version__ = "0.1.0"

from sgpg.errors import SgpgError  # noqa: F401
