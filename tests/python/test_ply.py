"""The core's PLY header parser, vertex byte ranges and header writer as the tiling uses them
(python/src/ply.cpp, pointfan.tiling): layouts, ranges read against pointfan.read, headers
against pointfan.write, in-place writes, and the errors the driver reports.

Run with Debian's interpreter:
``PF_PYTHON_PATH=build/release/python /usr/bin/python3 -m pytest -q tests/python/test_ply.py``.
"""

import pickle

import numpy as np
import pytest

import pointfan
from pointfan import tiling


def _cloud(n=500, seed=3, colors=True, normals=True):
    rng = np.random.default_rng(seed)
    # Coordinates that are not floats exactly: written as double, as the driver's output is.
    positions = rng.random((n, 3)) + 1e-9
    kwargs = {}
    if normals:
        n3 = rng.normal(size=(n, 3)).astype(np.float32)
        kwargs["normals"] = n3 / np.linalg.norm(n3, axis=1, keepdims=True)
    if colors:
        kwargs["colors"] = (rng.integers(0, 256, (n, 3)) / 255.0).astype(np.float32)
    return pointfan.Cloud(positions, **kwargs)


def _header_length(path):
    with open(path, "rb") as f:
        data = f.read(1 << 16)
    return data.index(b"end_header\n") + len(b"end_header\n")


def test_layout_of_a_written_file_gives_every_record_at_its_offset(tmp_path):
    path = str(tmp_path / "c.ply")
    cloud = _cloud()
    pointfan.write(path, cloud)
    layout = tiling.ply_layout(path)
    assert layout.count == len(cloud) and layout.format == "binary_little_endian"
    assert layout.offset == _header_length(path)
    assert layout.fields == [("x", "double", 0), ("y", "double", 8), ("z", "double", 16),
                             ("nx", "float", 24), ("ny", "float", 28), ("nz", "float", 32),
                             ("red", "uchar", 36), ("green", "uchar", 37), ("blue", "uchar", 38)]
    assert layout.record_size == 39 and layout.has_normals and layout.has_colors
    assert not layout.has_faces and layout.faces == 0
    # The raw records are the file's bytes of that range.
    with open(path, "rb") as f:
        f.seek(layout.offset + 17 * layout.record_size)
        expected = f.read(40 * layout.record_size)
    records = tiling.read_records(layout, 17, 40)
    assert records.tobytes() == expected
    np.testing.assert_array_equal(records["x"], cloud.positions[17:57, 0])


@pytest.mark.parametrize("order", ["<", ">"])
def test_ranges_decode_as_pointfan_read_decodes_the_whole_file(tmp_path, order):
    """Any byte order, integer colours of two widths, a scalar and an element before the
    vertices: every range equals the same rows of pointfan.read."""
    rng = np.random.default_rng(8)
    n = 300
    records = np.empty(n, dtype=[("tag", order + "u2"), ("x", order + "f4"), ("y", order + "f8"),
                                 ("z", order + "i2"), ("red", order + "u2"),
                                 ("green", order + "u2"), ("blue", "u1"), ("nx", order + "f4"),
                                 ("ny", order + "f4"), ("nz", order + "f4")])
    for name in records.dtype.names:
        kind = records.dtype[name].kind
        records[name] = (rng.integers(0, 200, n) if kind in "ui" else rng.random(n))
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    types = {"u2": "ushort", "f4": "float", "f8": "double", "i2": "short", "u1": "uchar"}
    lines = ["ply", f"format {fmt} 1.0", "element camera 1", "property double fov",
             f"element vertex {n}"]
    lines += [f"property {types[records.dtype[name].str[1:]]} {name}"
              for name in records.dtype.names]
    lines.append("end_header")
    path = str(tmp_path / "v.ply")
    with open(path, "wb") as f:
        f.write(("\n".join(lines) + "\n").encode())
        f.write(np.array([45.0], dtype=order + "f8").tobytes())
        f.write(records.tobytes())
    layout = tiling.ply_layout(path)
    assert layout.offset == _header_length(path) + 8
    whole = pointfan.read(path)
    for start, count in [(0, n), (0, 1), (n - 1, 1), (37, 100), (n, 0)]:
        positions, normals, colors = tiling.read_columns(layout, start, count)
        np.testing.assert_array_equal(positions, whole.positions[start:start + count])
        np.testing.assert_array_equal(normals, whole.normals[start:start + count])
        np.testing.assert_array_equal(colors, whole.colors[start:start + count])
    assert tiling.read_records(layout, 5, 3).tobytes() == records[5:8].tobytes()


def test_header_is_the_one_pointfan_write_writes(tmp_path):
    for colors, normals in [(True, True), (False, True), (False, False)]:
        path = str(tmp_path / "c.ply")
        cloud = _cloud(colors=colors, normals=normals)
        pointfan.write(path, cloud)
        properties = [(a, "double") for a in "xyz"]
        properties += [(a, "float") for a in ("nx", "ny", "nz")] if normals else []
        properties += [(a, "uchar") for a in ("red", "green", "blue")] if colors else []
        with open(path, "rb") as f:
            written = f.read(_header_length(path))
        assert tiling.ply_header(len(cloud), properties) == written
    header = tiling.ply_header(4, [("x", "float")], faces=2, comments=["comment two words"])
    assert header == (b"ply\nformat binary_little_endian 1.0\ncomment two words\nelement vertex 4\n"
                      b"property float x\nelement face 2\nproperty list uchar int vertex_indices\n"
                      b"end_header\n")
    with pytest.raises(tiling.TilingError, match="float16"):
        tiling.ply_header(1, [("x", "float16")])
    with pytest.raises(tiling.TilingError, match="not a PLY type and name"):
        tiling.ply_header(1, [("two words", "float")])


def test_records_written_in_place_read_back(tmp_path):
    cloud = _cloud(n=1000)
    source = str(tmp_path / "source.ply")
    pointfan.write(source, cloud)
    layout = tiling.ply_layout(source)
    rows = tiling.read_records(layout, 0, layout.count)
    out = str(tmp_path / "out.ply")
    header = tiling.ply_header(layout.count, [(name, kind) for name, kind, _ in layout.fields])
    with open(out, "wb") as f:
        f.write(header)
        f.truncate(len(header) + layout.count * layout.record_size)
    out_layout = tiling.ply_layout(out)
    # Ranges in any order, as the write tasks finish.
    for start in (600, 0, 300):
        tiling.write_records(out_layout, start, rows[start:start + 300])
    tiling.write_records(out_layout, 900, rows[900:])
    with open(source, "rb") as a, open(out, "rb") as b:
        assert a.read() == b.read()
    with pytest.raises(tiling.TilingError, match="is not a range of the 1000 vertices"):
        tiling.write_records(out_layout, 990, rows[:20])
    with pytest.raises(tiling.TilingError, match="is not a range"):
        tiling.write_records(out_layout, 0, rows.tobytes()[:-1])


def test_layouts_pickle_and_errors_are_tiling_errors(tmp_path):
    path = str(tmp_path / "c.ply")
    pointfan.write(path, _cloud())
    layout = tiling.ply_layout(path)
    again = pickle.loads(pickle.dumps(layout))
    assert (again.path, again.count, again.offset, again.record_size, again.fields) == (
        layout.path, layout.count, layout.offset, layout.record_size, layout.fields)
    np.testing.assert_array_equal(tiling.read_columns(again, 3, 4)[0],
                                  tiling.read_columns(layout, 3, 4)[0])
    # Files that are not binary PLY with fixed-size vertices have no layout.
    pointfan.write(str(tmp_path / "a.ply"), _cloud(), ascii=True)
    pointfan.write(str(tmp_path / "c.xyz"), _cloud())
    assert tiling.ply_layout(str(tmp_path / "a.ply")) is None
    assert tiling.ply_layout(str(tmp_path / "c.xyz")) is None
    # Missing, damaged and truncated files are TilingErrors (ValueErrors) naming the file.
    with pytest.raises(tiling.TilingError, match="missing.ply: no such file"):
        tiling.ply_layout(str(tmp_path / "missing.ply"))
    with open(path, "rb") as f:
        data = f.read()
    damaged = str(tmp_path / "damaged.ply")
    with open(damaged, "wb") as f:
        f.write(data.replace(b"element vertex 500", b"element vertex many"))
    with pytest.raises(tiling.TilingError, match="bad count 'many'"):
        tiling.ply_layout(damaged)
    truncated = str(tmp_path / "truncated.ply")
    with open(truncated, "wb") as f:
        f.write(data[:-10])
    with pytest.raises(tiling.TilingError, match="truncated: 500 vertices need"):
        tiling.ply_layout(truncated)
    with open(path, "wb") as f:
        f.write(data[:-10])
    with pytest.raises(tiling.TilingError, match="truncated at vertex 499"):
        tiling.read_columns(layout, 400, 100)
    with pytest.raises(tiling.TilingError, match="beyond the 500 vertices"):
        tiling.read_columns(layout, 400, 101)
    assert issubclass(tiling.TilingError, ValueError)
