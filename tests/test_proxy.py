import numpy as np
import pytest
import trimesh

from sgpg.errors import InputError
from sgpg.site.proxy import clean_mesh, load_proxy


def _box_on_ground(scale=1.0):
    box = trimesh.creation.box((10, 8, 6))
    box.apply_translation((0, 0, 3))
    ground = trimesh.Trimesh([[-20, -20, 0], [20, -20, 0], [20, 20, 0], [-20, 20, 0]], [[0, 1, 2], [0, 2, 3]])
    m = trimesh.util.concatenate([box, ground])
    m.apply_scale(scale)
    return m


def test_load_and_clean(tmp_path):
    m = _box_on_ground()
    # duplicate a face and add a degenerate one
    faces = np.vstack([m.faces, m.faces[:1], [[0, 0, 1]]])
    path = tmp_path / "p.ply"
    trimesh.Trimesh(m.vertices, faces, process=False).export(path)
    out = load_proxy(path)
    assert len(out.faces) == len(m.faces)


def test_inside_out_box_is_flipped():
    box = trimesh.creation.box((2, 2, 2))
    inverted = trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False)
    assert inverted.volume < 0
    assert clean_mesh(inverted).volume > 0


@pytest.mark.parametrize("content, message", [
    (b"", "cannot read|no triangle|empty"),
    (b"this is not a mesh\n", "cannot read|no triangle|empty|not a valid PLY"),
])
def test_unreadable(tmp_path, content, message):
    path = tmp_path / "bad.ply"
    path.write_bytes(content)
    with pytest.raises(InputError, match=message):
        load_proxy(path)


def test_missing_and_unsupported(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_proxy(tmp_path / "nope.obj")
    (tmp_path / "x.dwg").write_text("x")
    with pytest.raises(InputError, match="unsupported type"):
        load_proxy(tmp_path / "x.dwg")


def test_empty_mesh(tmp_path):
    path = tmp_path / "empty.obj"
    path.write_text("# nothing\nv 0 0 0\n")
    with pytest.raises(InputError):
        load_proxy(path)


def test_nan_coordinates():
    m = _box_on_ground()
    v = m.vertices.copy()
    v[3, 1] = np.nan
    with pytest.raises(InputError, match="NaN"):
        clean_mesh(trimesh.Trimesh(v, m.faces, process=False))


def test_unit_checks(tmp_path):
    mm = tmp_path / "mm.ply"
    _box_on_ground(1000.0).export(mm)
    with pytest.raises(InputError, match="millimetres.*--units"):
        load_proxy(mm)
    assert np.ptp(load_proxy(mm, units="mm").vertices[:, 0]) == pytest.approx(40.0)
    assert load_proxy(mm, size_check=False) is not None
    km = tmp_path / "km.ply"
    _box_on_ground(0.001).export(km)
    with pytest.raises(InputError, match="kilometres.*--units km"):
        load_proxy(km)
    with pytest.raises(InputError, match="unknown units"):
        load_proxy(km, units="parsec")
