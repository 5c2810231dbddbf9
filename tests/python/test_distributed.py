"""Tiled processing on Dask (pointfan.distributed) against the single-machine module.

A 200,000-point bunny sampling (fixed seed) in 8 tiles on a LocalCluster of 2 workers.

Run with Debian's interpreter, which sees Debian's numpy and Dask (a bare `python3` or
`pytest` may be another one first on PATH; conftest.py then stops with that message):
``PF_PYTHON_PATH=build/release/python /usr/bin/python3 -m pytest -q tests/python``.
"""

import glob
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import pointfan
from pointfan import distributed
from conftest import BUNNY_POINTS, BUNNY_TILES, common_rows, sorted_rows

#: Normals (with their orientation) equal to the single-machine ones for this share of points.
NORMALS_AGREEMENT = 0.9999
#: Fan triangles (as vertex sets) in common with the single-machine ones: rings equal exactly
#: wherever the tile holds the neighbourhood, so only kNN ties could differ.
FANS_AGREEMENT = 0.999
#: Smoothed positions within this fraction of the bounding-box diagonal of the single-machine
#: result (the tiles run the same Jacobi steps on the same rings).
SMOOTH_TOLERANCE = 1e-6
#: Iterations of the smoothing test: each needs a halo of two ring hops more, and the suite
#: must stay within a few minutes on 2 cores.
SMOOTH_ITERATIONS = 3
#: The tiled reduction deletes per tile (halo points kept as context), so it is not the same
#: point set; its distance to the original is within this fraction of the single-machine one.
REDUCE_DISTANCE_RATIO = 0.05
REDUCE_KEEP = 0.1
#: A normal counts as equal when the cosine to the single-machine one exceeds this (both are
#: float32 plane normals of the same candidates, so equal up to rounding).
SAME_NORMAL_COSINE = 0.999


@pytest.fixture(scope="session")
def tile_points():
    return BUNNY_POINTS // BUNNY_TILES


def _run(dask_client, op, bunny_ply, tmp_path, tile_points, **options):
    out = str(tmp_path / f"{op}.ply")
    index = distributed.run(op, bunny_ply, out, client=dask_client, tile_points=tile_points,
                            work_dir=str(tmp_path), chunk_points=BUNNY_POINTS // 2, **options)
    assert len(index["tiles"]) == BUNNY_TILES
    assert os.path.isfile(os.path.splitext(out)[0] + ".json")
    return out, index


@pytest.fixture(scope="session")
def distributed_normals(dask_client, bunny_ply, tmp_path_factory, tile_points):
    return _run(dask_client, "normals", bunny_ply, tmp_path_factory.mktemp("normals"),
                tile_points)



def test_normals_equal_the_single_machine_ones(bunny_cloud, distributed_normals):
    out, index = distributed_normals
    single = pointfan.normals(bunny_cloud).normals
    tiled = pointfan.read(out)
    np.testing.assert_array_equal(tiled.positions, bunny_cloud.positions)
    cosine = np.einsum("ij,ij->i", tiled.normals, single)
    agreement = np.count_nonzero(cosine > SAME_NORMAL_COSINE) / len(cosine)
    assert agreement >= NORMALS_AGREEMENT, (
        f"{np.count_nonzero(cosine <= SAME_NORMAL_COSINE)} normals differ "
        f"({np.count_nonzero(cosine < -SAME_NORMAL_COSINE)} flipped)")
    assert index["retries"] == 0 and all(t["halo_points"] > 0 for t in index["tiles"])


def test_fan_triangles_equal_the_single_machine_ones(dask_client, bunny_cloud, bunny_ply,
                                                     tmp_path, tile_points):
    out, index = _run(dask_client, "fans", bunny_ply, tmp_path, tile_points)
    single = pointfan.fans(bunny_cloud, triangles="all")  # the tiles make the paper's fans
    tiled = pointfan.read_mesh(out)
    a, b = sorted_rows(single.mesh.faces), sorted_rows(tiled.faces)
    common = common_rows(a, b)
    differ = len(a) + len(b) - 2 * common
    print(f"fans: {len(a)} single-machine, {len(b)} tiled triangles, {differ} differ")
    assert common / max(len(a), len(b)) >= FANS_AGREEMENT, f"{differ} triangles differ"
    assert index["triangles"] == len(b)
    assert index["triangles_before_dedup"] == single.triangles_before_dedup
    # Orientation: every tiled triangle is counter-clockwise about its vertices' normals.
    faces = tiled.faces.astype(np.int64)
    p, n = tiled.vertices.positions, tiled.vertices.normals
    face_normal = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    facing = np.einsum("ij,ij->i", face_normal, n[faces].sum(axis=1))
    assert np.count_nonzero(facing > 0) / len(faces) >= FANS_AGREEMENT


def test_smoothing_equals_the_single_machine_result(dask_client, bunny_cloud, bunny_ply,
                                                    tmp_path, tile_points):
    out, index = _run(dask_client, "smooth", bunny_ply, tmp_path, tile_points,
                      iterations=SMOOTH_ITERATIONS)
    single = pointfan.smooth(bunny_cloud, iterations=SMOOTH_ITERATIONS,
                             update_normals=False).cloud.positions
    tiled = pointfan.read(out).positions
    lo, hi = bunny_cloud.bbox
    diagonal = float(np.linalg.norm(hi - lo))
    worst = float(np.abs(tiled - single).max())
    assert worst <= SMOOTH_TOLERANCE * diagonal, f"largest difference {worst}"
    assert index["iterations"] == SMOOTH_ITERATIONS


def test_reduction_is_as_close_to_the_original_as_on_one_machine(dask_client, bunny_cloud,
                                                                 bunny_ply, tmp_path,
                                                                 tile_points):
    out, index = _run(dask_client, "reduce", bunny_ply, tmp_path, tile_points, keep=REDUCE_KEEP)
    tiled = pointfan.read(out)
    single = pointfan.reduce(bunny_cloud, keep=REDUCE_KEEP, record_details=False).cloud
    assert abs(len(tiled) - len(single)) <= BUNNY_TILES  # one rounding per tile
    d_single = pointfan.distance_to_fans(bunny_cloud, single).mean
    d_tiled = pointfan.distance_to_fans(bunny_cloud, tiled).mean
    assert abs(d_tiled - d_single) <= REDUCE_DISTANCE_RATIO * d_single, (d_tiled, d_single)
    # Every kept point is an original point.
    originals = {tuple(p) for p in bunny_cloud.positions[:: 1].tolist()}
    assert all(tuple(p) in originals for p in tiled.positions[:1000].tolist())


def test_a_worker_killed_during_the_run_does_not_change_the_output(
        dask_client, bunny_ply, tmp_path, tile_points, distributed_normals):
    reference, _ = distributed_normals
    out = str(tmp_path / "killed.ply")
    outcome = {}

    def work():
        try:
            outcome["index"] = distributed.run("normals", bunny_ply, out, client=dask_client,
                                               tile_points=tile_points, work_dir=str(tmp_path),
                                               chunk_points=BUNNY_POINTS // 2)
        except BaseException as error:  # reported by the assertion below
            outcome["error"] = error

    thread = threading.Thread(target=work)
    thread.start()
    deadline = time.time() + 120
    killed = None
    while time.time() < deadline and thread.is_alive():
        if glob.glob(str(tmp_path / "pointfan-work-*" / "tile-*.npz")):
            pids = dask_client.run(os.getpid)
            killed = sorted(pids.values())[0]
            os.kill(killed, signal.SIGKILL)
            break
        time.sleep(0.05)
    thread.join(300)
    assert killed is not None, "the run ended before a tile was done"
    assert "error" not in outcome, repr(outcome.get("error"))
    with open(reference, "rb") as a, open(out, "rb") as b:
        assert a.read() == b.read()
    dask_client.wait_for_workers(2, timeout=60)


def test_a_tile_smaller_than_a_neighbourhood_is_refused(bunny_ply, tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "pointfan.distributed", "fans", bunny_ply, "--out",
         str(tmp_path / "x.ply"), "--tile-points", "10"], capture_output=True, text=True)
    assert result.returncode == 2
    assert "smaller than a neighbourhood" in result.stderr
    assert result.stderr.startswith("pointfan: error:") and result.stderr.count("\n") == 1
    assert not os.path.exists(tmp_path / "x.ply")


def test_bad_input_is_one_line_and_exit_code_2(tmp_path):
    missing = str(tmp_path / "missing.ply")
    result = subprocess.run([sys.executable, "-m", "pointfan.distributed", "normals", missing,
                             "--out", str(tmp_path / "x.ply")], capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr == f"pointfan: error: {missing}: no such file\n"


@pytest.mark.parametrize("at_query", [False, True])
def test_a_non_finite_vertex_is_named(dask_client, tmp_path, at_query):
    """A NaN anywhere in the input stops the run with the vertex's own index, whether the
    driver meets it among the halo's query points (read one by one) or in a chunk's scan (which
    looks for it only when the chunk's box is not finite); no output, no work folder left."""
    rng = np.random.default_rng(5)
    n = 20000
    points = np.column_stack([rng.random(n), rng.random(n), 0.01 * rng.random(n)])
    queries = distributed.tiling.query_indices(n, distributed.HALO_QUERIES)
    bad = int(queries[7]) if at_query else int(np.setdiff1d(np.arange(n), queries)[12345])
    points[bad, 1] = np.nan
    path = str(tmp_path / "nan.ply")
    pointfan.write(path, pointfan.Cloud(points))
    out = str(tmp_path / "nan-normals.ply")
    work = tmp_path / "work"
    work.mkdir()
    with pytest.raises(distributed.tiling.TilingError,
                       match=f"vertex {bad}: coordinate is not finite"):
        distributed.run("normals", path, out, client=dask_client, tile_points=n // 4,
                        work_dir=str(work))
    assert not os.path.exists(out)
    assert os.listdir(work) == []


def _direct_writes_on_workers(value):
    os.environ["POINTFAN_DIRECT_WRITES"] = value
    distributed.tiling.direct_writes.cache_clear()


def test_direct_writes_give_the_same_output_file(dask_client, tmp_path):
    """The write stage past the page cache (O_DIRECT, what this project's VM gets by default)
    and through it give the same bytes, with chunk ranges that start and end off the 4 KiB
    pages (7,000 vertices of 36 bytes), each worker deciding for itself."""
    rng = np.random.default_rng(11)
    n = 40000
    points = np.column_stack([rng.random(n), rng.random(n), 0.02 * rng.random(n)])
    path = str(tmp_path / "terrain.ply")
    pointfan.write(path, pointfan.Cloud(points))
    outputs = {}
    try:
        for value in ("0", "1"):
            dask_client.run(_direct_writes_on_workers, value)
            out = str(tmp_path / f"fans-{value}.ply")
            index = distributed.run("fans", path, out, client=dask_client, tile_points=n // 4,
                                    chunk_points=7000, work_dir=str(tmp_path))
            assert index["direct_writes"] == {"chunks": 6 if value == "1" else 0, "of": 6}
            with open(out, "rb") as f:
                outputs[value] = f.read()
    finally:
        dask_client.run(_direct_writes_on_workers, "")
    assert outputs["0"] == outputs["1"]


def test_halo_verification_widens_a_too_small_halo(dask_client, tmp_path):
    """A halo made too narrow on purpose is detected per tile and widened; the result is
    still the single-machine one."""
    rng = np.random.default_rng(2)
    n = 6000
    points = np.column_stack([rng.random(n), rng.random(n), 0.01 * rng.random(n)])
    cloud = pointfan.Cloud(points)
    path = str(tmp_path / "slab.ply")
    pointfan.write(path, cloud)
    old = distributed.tiling.HALO_SAFETY
    distributed.tiling.HALO_SAFETY = 0.2
    try:
        out = str(tmp_path / "slab-normals.ply")
        index = distributed.run("normals", path, out, client=dask_client, tile_points=n // 4,
                                work_dir=str(tmp_path))
    finally:
        distributed.tiling.HALO_SAFETY = old
    assert index["retries"] > 0
    single = pointfan.normals(cloud).normals
    cosine = np.einsum("ij,ij->i", pointfan.read(out).normals, single)
    assert (np.abs(cosine) > SAME_NORMAL_COSINE).all()


def _kd_split_plainly(sample, tiles):
    """kd_split's definition written out in NumPy (as pointfan.tiling did it before the core
    took it over): (nodes, lo, hi)."""
    lo_list, hi_list, nodes = [], [], []

    def build(points, lo, hi, t):
        me = len(nodes)
        nodes.append(None)
        if t == 1 or len(points) < 2:
            nodes[me] = [-1.0, 0.0, float(len(lo_list)), 0.0]
            lo_list.append(lo.copy())
            hi_list.append(hi.copy())
            return me
        axis = int(np.argmax(points.max(axis=0) - points.min(axis=0)))
        left_t = t // 2
        value = float(np.quantile(points[:, axis], left_t / t))
        left = points[:, axis] < value
        if not left.any() or left.all():
            value = float(np.median(points[:, axis]))
            left = points[:, axis] < value
            if not left.any():
                nodes[me] = [-1.0, 0.0, float(len(lo_list)), 0.0]
                lo_list.append(lo.copy())
                hi_list.append(hi.copy())
                return me
        left_hi, right_lo = hi.copy(), lo.copy()
        left_hi[axis] = right_lo[axis] = value
        a = build(points[left], lo, left_hi, left_t)
        b = build(points[~left], right_lo, hi, t - left_t)
        nodes[me] = [float(axis), value, float(a), float(b)]
        return me

    inf = np.full(3, np.inf)
    build(np.asarray(sample, dtype=np.float64), -inf, inf, tiles)
    return np.array(nodes), np.array(lo_list), np.array(hi_list)


@pytest.mark.parametrize("kind", ["uniform", "terrain", "ties", "few"])
def test_the_kd_split_equals_its_plain_definition(kind):
    """The core's kd split (tile_split) gives the split values, tree and boxes of the NumPy
    definition bit for bit: uniform points, a flat terrain, integer coordinates with many ties
    (the median fallback and boxes that cannot be split), fewer points than tiles."""
    rng = np.random.default_rng(11)
    sample = {"uniform": lambda: rng.random((5000, 3)),
              "terrain": lambda: rng.random((20000, 3)) * [1000.0, 700.0, 3.0],
              "ties": lambda: rng.integers(0, 4, (3000, 3)).astype(float),
              "few": lambda: rng.random((5, 3))}[kind]()
    for tiles in (1, 2, 3, 7, 10, 64, 100, 129):
        got = distributed.tiling.kd_split(sample, tiles)
        nodes, lo, hi = _kd_split_plainly(sample, tiles)
        np.testing.assert_array_equal(got.nodes, nodes)
        np.testing.assert_array_equal(got.lo, lo)
        np.testing.assert_array_equal(got.hi, hi)
    with pytest.raises(ValueError):
        distributed.tiling.kd_split(np.empty((0, 3)), 4)


def _owner_oracle(tiles, positions):
    """The owner of each point by box membership (cells are half-open, lo <= x < hi)."""
    inside = np.all((positions[:, None, :] >= tiles.lo[None]) &
                    (positions[:, None, :] < tiles.hi[None]), axis=2)
    assert (inside.sum(axis=1) == 1).all()
    return np.argmax(inside, axis=1)


def test_the_partition_matches_box_membership():
    """tile_partition (C++) against brute force: owner by box, rank by counting, halo copies
    by the closed extended boxes, each tile's members own-then-halo and ascending."""
    rng = np.random.default_rng(5)
    positions = rng.random((4000, 3)) * [1.0, 2.0, 0.1]
    positions[:50] = positions[50:100]  # duplicates, on both sides of a split or not
    tiles = distributed.tiling.kd_split(positions[::3], 7)
    halo = np.linspace(0.02, 0.08, len(tiles))
    ext_lo, ext_hi = distributed.tiling.extended_boxes(tiles, halo)
    part = pointfan._pointfan.tile_partition(positions, tiles.nodes, ext_lo, ext_hi)
    owner = _owner_oracle(tiles, positions)
    np.testing.assert_array_equal(part["owner"], owner)
    np.testing.assert_array_equal(tiles.owner(positions), owner)
    rank = np.array([np.count_nonzero(owner[:i] == owner[i]) for i in range(len(owner))])
    np.testing.assert_array_equal(part["rank"], rank)
    for t in range(len(tiles)):
        own = np.flatnonzero(owner == t)
        copies = np.flatnonzero(distributed.tiling.in_box(positions, ext_lo[t], ext_hi[t]) &
                                (owner != t))
        a, b = part["offsets"][t], part["offsets"][t + 1]
        np.testing.assert_array_equal(part["members"][a:b], np.concatenate([own, copies]))
        assert tuple(part["counts"][t]) == (len(own), len(copies))


@pytest.mark.parametrize("normals,colors", [(False, False), (True, False), (True, True)])
def test_the_partition_records_hold_each_member_s_fields(normals, colors, tmp_path):
    """tile_records (C++, one pass) against the fields set one by one: every member's global
    index, owner, rank, position and (where the input has them) normal and colour, in the
    members' order, at the offsets of the driver's record dtype; and the partition files'
    short records, gathered per tile, the same records."""
    rng = np.random.default_rng(8)
    n, start = 3000, 7_000_000_000  # a start beyond 2^32: ids stay int64
    positions = rng.random((n, 3))
    nrm = rng.standard_normal((n, 3)).astype(np.float32) if normals else None
    col = rng.random((n, 3)).astype(np.float32) if colors else None
    tiles = distributed.tiling.kd_split(positions[::3], 5)
    ext_lo, ext_hi = distributed.tiling.extended_boxes(tiles, 0.05)
    part = pointfan._pointfan.tile_partition(positions, tiles.nodes, ext_lo, ext_hi)
    members = part["members"]
    assert len(members) > n  # halo copies: some points twice

    class Layout:
        has_normals, has_colors = normals, colors

    records = distributed._records(Layout, start, members, part["owner"], part["rank"],
                                   positions, nrm, col)
    assert records.dtype == distributed._record_dtype(Layout) and len(records) == len(members)
    np.testing.assert_array_equal(records["id"], start + members)
    np.testing.assert_array_equal(records["owner"], part["owner"][members])
    np.testing.assert_array_equal(records["rank"], part["rank"][members])
    np.testing.assert_array_equal(records["pos"], positions[members])
    if normals:
        np.testing.assert_array_equal(records["normal"], nrm[members])
    if colors:
        np.testing.assert_array_equal(records["color"], col[members])
    with pytest.raises(pointfan.InputError, match="out of range"):
        distributed._records(Layout, start, np.array([n]), part["owner"], part["rank"],
                             positions, nrm, col)
    # The partition task's way: tile_partition writes the short run records itself, in the
    # chunk's order into each tile's runs (buffers of 2,048 records: 30,000 points in 5 tiles
    # fill several), and tile_gather reads a tile's blocks back as the tile records of its
    # members, sorted by global index; here the chunk is cut in three, as the driver's chunks.
    big = 30_000
    positions = rng.random((big, 3))
    nrm = rng.standard_normal((big, 3)).astype(np.float32) if normals else None
    col = rng.random((big, 3)).astype(np.float32) if colors else None
    tiles = distributed.tiling.kd_split(positions[::3], 5)
    ext_lo, ext_hi = distributed.tiling.extended_boxes(tiles, 0.05)
    cuts = [(0, 12_000), (12_000, 12_000), (24_000, 6_000)]
    base = 5_000_000_000  # vertex of the first chunk: ids beyond 2^32
    paths, blocks, own = [], [], []
    for c, (a, m) in enumerate(cuts):
        sl = slice(a, a + m)
        chunk = [x[sl] if x is not None else None for x in (positions, nrm, col)]
        path = tmp_path / f"part-{c}.bin"
        written = pointfan._pointfan.tile_partition(chunk[0], tiles.nodes, ext_lo, ext_hi,
                                                    normals=chunk[1], colors=chunk[2],
                                                    path=str(path))
        reference = pointfan._pointfan.tile_partition(chunk[0], tiles.nodes, ext_lo, ext_hi)
        assert len(written["members"]) == 0
        np.testing.assert_array_equal(written["counts"], reference["counts"])
        extra = 12 * (normals + colors)
        sizes = written["counts"] @ np.array([28 + extra, 36 + extra])
        np.testing.assert_array_equal(np.diff(written["bytes"]), sizes)
        assert path.stat().st_size == written["bytes"][-1]
        paths.append(str(path))
        blocks.append(written["bytes"])
        own.append(written["counts"][:, 0])
        reference["start"] = base + a
        cuts[c] = (reference, chunk)
    blocks, own = np.array(blocks), np.array(own)
    for t in range(len(tiles)):
        gathered = pointfan._pointfan.tile_gather(
            t, paths, np.array([base + 0, base + 12_000, base + 24_000]), blocks[:, t:t + 2],
            own[:, t], normals=normals, colors=colors).view(distributed._record_dtype(Layout))
        expected = []
        for reference, chunk in cuts:
            a, b = reference["offsets"][t], reference["offsets"][t + 1]
            members = np.sort(reference["members"][a:b])
            expected.append(distributed._records(Layout, reference["start"], members,
                                                 reference["owner"], reference["rank"],
                                                 *chunk))
        expected = np.concatenate(expected)
        assert len(gathered) > 0 and np.all(np.diff(gathered["id"]) > 0)
        assert gathered.tobytes() == expected.tobytes()
    with pytest.raises(pointfan.InputError, match="not 1 own records"):
        pointfan._pointfan.tile_gather(0, paths[:1], np.array([0]), np.array([[0, 29]]),
                                       np.array([1]), normals=normals, colors=colors)


@pytest.mark.parametrize("normals,colors", [(False, False), (True, True)])
def test_the_partition_of_a_file_range_is_that_of_its_arrays(normals, colors, tmp_path):
    """tile_partition_range (the partition task: the core reads the chunk itself, into memory
    it keeps from call to call) writes the bytes tile_partition(path=) writes for the same
    vertices read by layout.read, chunk after chunk of different sizes and tile counts (the
    scratch of one call must not leak into the next); 400,000 points in 3 tiles (11 MB of
    records) fill the direct writer's 4 MiB buffers twice, one written while the next fills."""
    rng = np.random.default_rng(9)
    n = 400_000
    positions = rng.random((n, 3))
    nrm = rng.standard_normal((n, 3)).astype(np.float32) if normals else None
    if normals:
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    col = rng.random((n, 3)).astype(np.float32) if colors else None
    path = tmp_path / "cloud.ply"
    pointfan.write(str(path), pointfan.Cloud(positions, normals=nrm, colors=col))
    layout = distributed.tiling.ply_layout(path)
    assert (layout.has_normals, layout.has_colors) == (normals, colors)
    for tile_count, (start, count) in [(6, (0, 12_000)), (3, (12_000, 8_000)), (6, (500, 300)),
                                       (3, (0, n))]:
        tiles = distributed.tiling.kd_split(positions[::4], tile_count)
        ext_lo, ext_hi = distributed.tiling.extended_boxes(tiles, 0.04)
        got = distributed.tiling.partition_range(layout, start, count, tiles, ext_lo, ext_hi,
                                                 tmp_path / "range.bin")
        p, nn, cc = distributed.tiling.read_columns(layout, start, count)
        want = pointfan._pointfan.tile_partition(p, tiles.nodes, ext_lo, ext_hi, normals=nn,
                                                 colors=cc, path=str(tmp_path / "arrays.bin"))
        np.testing.assert_array_equal(got["counts"], want["counts"])
        np.testing.assert_array_equal(got["bytes"], want["bytes"])
        assert ((tmp_path / "range.bin").read_bytes() == (tmp_path / "arrays.bin").read_bytes())
        # Past the page cache (each run's whole pages with O_DIRECT, its partial first and last
        # page through the cache): the same file; read back either way, the same tile records.
        direct = distributed.tiling.partition_range(layout, start, count, tiles, ext_lo, ext_hi,
                                                    tmp_path / "direct.bin", direct=True)
        np.testing.assert_array_equal(direct["bytes"], want["bytes"])
        assert ((tmp_path / "direct.bin").read_bytes() == (tmp_path / "arrays.bin").read_bytes())
        for t in range(tile_count):
            block = np.array([want["bytes"][t:t + 2]])
            own = np.array([want["counts"][t, 0]])
            gathered = [pointfan._pointfan.tile_gather(
                t, [str(tmp_path / name)], np.array([start]), block, own, normals=normals,
                colors=colors, direct=way) for name, way in (("arrays.bin", False),
                                                           ("direct.bin", True))]
            assert gathered[0].tobytes() == gathered[1].tobytes()
    with pytest.raises(pointfan.InputError, match="shorter than its blocks"):
        pointfan._pointfan.tile_gather(0, [str(tmp_path / "direct.bin")], np.array([0]),
                                       np.array([[0, 10 ** 7 * 28]]), np.array([10 ** 7]),
                                       direct=True)
    with pytest.raises(distributed.tiling.TilingError, match="beyond the"):
        distributed.tiling.partition_range(layout, n - 10, 20, tiles, ext_lo, ext_hi,
                                           tmp_path / "range.bin")

def test_a_tile_does_not_depend_on_its_thread_count(bunny_cloud):
    """The one-call tile pipeline gives the same normals, pieces and face records on one thread
    as on two (the core's rings, tree and fans do not depend on the thread count)."""
    positions = bunny_cloud.positions
    tiles = distributed.tiling.kd_split(positions[::10], BUNNY_TILES)
    t, halo = 0, 0.04
    lo, hi = tiles.lo[t] - halo, tiles.hi[t] + halo
    inside = np.flatnonzero(distributed.tiling.in_box(positions, lo, hi))
    own = tiles.owner(positions[inside]) == t
    runs = [pointfan._pointfan.tile_fans(positions[inside], own, lo.tolist(), hi.tolist(),
                                         tiles.lo[t].tolist(), tiles.hi[t].tolist(),
                                         threads=threads, ids=inside)
            for threads in (1, 2)]
    assert runs[0]["halo_failures"] == 0 and len(runs[0]["faces"]) > 0
    for name in ("normals", "labels", "exact", "computed", "faces", "piece_top"):
        np.testing.assert_array_equal(runs[0][name], runs[1][name], err_msg=name)
    assert runs[0]["face_runs"] == runs[1]["face_runs"]
    # Rings only where they can reach the own points: fewer than all tile points here.
    assert own.sum() <= runs[0]["computed"].sum() < len(inside)


def test_tile_threads_share_the_cores_among_the_dask_threads(dask_client, tmp_path):
    threads = distributed._check_workers(dask_client, [("folder", str(tmp_path))])
    cores = len(os.sched_getaffinity(0))
    dask_threads = sum(w["nthreads"] for w in dask_client.scheduler_info()["workers"].values())
    assert threads == {socket.gethostname(): max(1, cores // dask_threads)}


@pytest.mark.parametrize("flipped", [False, True])
def test_a_tile_s_faces_copied_and_turned_once_survive_reruns(tmp_path, flipped):
    """The copy task puts a tile's face records into the output at its face offset, marks the
    tile copied and deletes its records; the flip task turns the runs of the flipped pieces in
    place. Each run again (its worker died after it) leaves the output as it was: the copy does
    not copy twice, the flip does not turn back."""
    class Layout:
        has_normals, has_colors = False, False

    vertex_dtype = distributed._vertex_dtype("fans", Layout)
    faces = np.zeros(3, dtype=distributed._FACE_DTYPE)
    faces["n"] = 3
    faces["v"] = [[0, 1, 2], [1, 3, 2], [2, 3, 4]]
    folder = tmp_path / "work"
    folder.mkdir()
    faces.tofile(distributed._tile_path(str(folder), 0, "faces.bin"))
    out = tmp_path / "out.ply"
    header = distributed._ply_header(vertex_dtype, 5, 0)
    with open(out, "wb") as f:
        f.write(header)
        f.truncate(len(header) + 5 * vertex_dtype.itemsize)
    layout = distributed.tiling.ply_layout(str(out))
    # The tile's faces come after one face of another tile (face_offset 1), in two pieces.
    copy = dict(t=0, face_offset=1, triangles=3, folder=str(folder), out_layout=layout)
    flip = dict(t=0, face_offset=1, flips=[7] if flipped else [], face_runs=[(3, 1), (7, 2)],
                folder=str(folder), out_layout=layout)
    distributed._copy_faces(**copy)
    assert not os.path.exists(distributed._tile_path(str(folder), 0, "faces.bin"))
    distributed._copy_faces(**copy)
    distributed._flip_faces(**flip)
    start = len(header) + 5 * vertex_dtype.itemsize
    written = np.fromfile(out, dtype=distributed._FACE_DTYPE, count=4, offset=start)
    expected = faces.copy()
    if flipped:
        expected["v"][1:] = expected["v"][1:][:, [0, 2, 1]]
    np.testing.assert_array_equal(written[1:], expected)
    assert written[0]["n"] == 0  # the other tile's place is left alone
    before = out.read_bytes()
    distributed._flip_faces(**flip)
    distributed._copy_faces(**copy)
    assert out.read_bytes() == before
    # The header with the count is as long as the one the faces were placed after.
    assert len(distributed._ply_header(vertex_dtype, 5, 4)) == len(header)
    assert len(distributed._ply_header(vertex_dtype, 5, 10 ** 18)) == len(header)


@pytest.mark.parametrize("op,colors,n", [("fans", False, 3000), ("fans", True, 3000),
                                         ("smooth", True, 3000), ("fans", False, 300_000)])
def test_a_chunk_s_vertex_records_are_the_tiles_rows_in_the_chunk_s_order(op, colors, n,
                                                                           tmp_path):
    """tile_vertices (one pass in the core) writes what the NumPy assembly gives: per vertex in
    the chunk's order the next row of its owner tile's results from the chunk's first row on,
    normals turned for the flipped pieces, colours as rounded uchar, nothing outside the range.
    300,000 records of 36 bytes are more than two of the direct writer's 4 MiB buffers, one
    written by another thread while the next is filled."""
    rng = np.random.default_rng(3)
    first = 7
    positions = rng.random((n, 3))
    col = rng.random((n, 3)).astype(np.float32) if colors else None
    if colors:
        col[:3] = [[0.5 / 255, 1.5 / 255, 1.0], [0.0, 254.5 / 255, 2.5 / 255], [1.0, 1.0, 1.0]]
    tiles = distributed.tiling.kd_split(positions[::2], 5)
    owner = tiles.owner(positions)
    counts = np.bincount(owner, minlength=len(tiles))
    rows0 = rng.integers(0, 40, len(tiles))  # the chunks before this one
    smooth = op == "smooth"
    values = [(rng.random((rows0[t] + counts[t] + 5, 3)) if smooth else
               rng.standard_normal((rows0[t] + counts[t] + 5, 3)).astype(np.float32))
              for t in range(len(tiles))]
    labels = [rng.integers(0, 3, len(v)).astype(np.int32) for v in values]
    flips = [[1] if t % 2 else [] for t in range(len(tiles))]

    class Layout:
        has_normals, has_colors = False, colors

    vertex_dtype = distributed._vertex_dtype(op, Layout)
    expected = np.empty(n, dtype=vertex_dtype)
    got_values = np.empty((n, 3), dtype=values[0].dtype)
    for t in range(len(tiles)):
        at = np.flatnonzero(owner == t)
        block = values[t][rows0[t]:rows0[t] + len(at)].copy()
        if not smooth:
            turned = np.isin(labels[t][rows0[t]:rows0[t] + len(at)], flips[t])
            block[turned] *= -1
        got_values[at] = block
    distributed._fill_rows(expected, got_values if smooth else positions,
                           None if smooth else got_values, col)
    out = tmp_path / "out.bin"
    size = vertex_dtype.itemsize
    out.write_bytes(b"\xab" * ((n + first + 3) * size))
    pointfan._pointfan.tile_vertices(str(out), first * size, positions, col, tiles.nodes, values,
                                     rows0, [None if smooth else x for x in labels], flips, size)
    data = out.read_bytes()
    assert data[first * size:(first + n) * size] == expected.tobytes()
    assert data[:first * size] == b"\xab" * (first * size)
    assert data[(first + n) * size:] == b"\xab" * (3 * size)
    # Past the page cache (O_DIRECT for the range's aligned middle, here from an unaligned
    # offset): the same bytes, nothing outside the range touched.
    direct = tmp_path / "direct.bin"
    direct.write_bytes(b"\xab" * ((n + first + 3) * size))
    pointfan._pointfan.tile_vertices(str(direct), first * size, positions, col, tiles.nodes,
                                     values, rows0, [None if smooth else x for x in labels], flips,
                                     size, direct=True)
    assert direct.read_bytes() == data
    with pytest.raises(ValueError, match="rows"):
        short = [v[:rows0[t] + max(0, counts[t] - 1)] for t, v in enumerate(values)]
        pointfan._pointfan.tile_vertices(str(out), 0, positions, col, tiles.nodes, short, rows0,
                                         [None] * len(tiles), flips, size)
    # The write task's way: the core reads the chunk (positions and colours) from the input
    # itself, into memory it keeps from call to call; the same bytes as from the arrays read.
    ply = tmp_path / "input.ply"
    pointfan.write(str(ply), pointfan.Cloud(positions, colors=col))
    layout = distributed.tiling.ply_layout(ply)
    for start, count in [(0, n), (100, 1000)]:
        p, _, c = distributed.tiling.read_columns(layout, start, count)
        sub = tiles.owner(p)
        rows = rows0 + np.bincount(owner[:start], minlength=len(tiles))
        want, got = tmp_path / "want.bin", tmp_path / "got.bin"
        for f in (want, got):
            f.write_bytes(b"\xab" * ((count + 2) * size))
        pointfan._pointfan.tile_vertices(str(want), size, p, c if colors else None, tiles.nodes,
                                         values, rows, [None if smooth else x for x in labels],
                                         flips, size)
        pointfan._pointfan.tile_vertices_range(str(got), size, layout, start, count, colors,
                                               tiles.nodes, values, rows,
                                               [None if smooth else x for x in labels], flips,
                                               size)
        assert len(sub) == count and got.read_bytes() == want.read_bytes()
        got.write_bytes(b"\xab" * ((count + 2) * size))
        pointfan._pointfan.tile_vertices_range(str(got), size, layout, start, count, colors,
                                               tiles.nodes, values, rows,
                                               [None if smooth else x for x in labels], flips,
                                               size, direct=True)
        assert got.read_bytes() == want.read_bytes()


@pytest.mark.parametrize("order", ["<", ">"])
def test_query_points_read_one_by_one_equal_the_core_s_decoding(order, tmp_path):
    """read_positions_at (one pread per record, no read-ahead) gives the positions the core's
    reader decodes, for float32 records in either byte order with other properties between;
    an index beyond the vertices is refused."""
    rng = np.random.default_rng(4)
    n = 500
    dtype = np.dtype([("x", order + "f4"), ("red", "u1"), ("y", order + "f4"),
                      ("z", order + "f4"), ("s", order + "f8")])
    rows = np.zeros(n, dtype=dtype)
    for name in ("x", "y", "z", "s"):
        rows[name] = rng.standard_normal(n)
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    header = (f"ply\nformat {fmt} 1.0\nelement vertex {n}\nproperty float x\n"
              "property uchar red\nproperty float y\nproperty float z\nproperty double s\n"
              "end_header\n").encode()
    path = tmp_path / "cloud.ply"
    path.write_bytes(header + rows.tobytes())
    layout = distributed.tiling.ply_layout(str(path))
    ids = np.array([0, 3, 250, 499, 3])
    got = distributed.tiling.read_positions_at(layout, ids)
    expected = np.concatenate([distributed.tiling.read_columns(layout, int(i), 1)[0]
                               for i in ids])
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, expected)
    with pytest.raises(ValueError, match="out of range"):
        distributed.tiling.read_positions_at(layout, [n])


def test_the_driver_s_own_workers_keep_the_memory_a_tile_frees(dask_client, tmp_path):
    """The LocalCluster the driver starts itself (the command line, in a process of its own)
    runs its workers with machine.KEEP_FREED_MEMORY instead of Dask's
    MALLOC_TRIM_THRESHOLD_=65536, and the index says so; workers started without it (the
    test's plain LocalCluster) are counted as not, and the driver's log says how to start them.
    The output is the same either way."""
    rng = np.random.default_rng(8)
    n = 20000
    path = str(tmp_path / "plane.ply")
    pointfan.write(path, pointfan.Cloud(np.column_stack([rng.random(n), rng.random(n),
                                                         0.01 * rng.random(n)])))
    own = subprocess.run(
        [sys.executable, "-m", "pointfan.distributed", "normals", path, "--out",
         str(tmp_path / "own.ply"), "--workers", "1", "--tile-points", str(n // 4),
         "--work-dir", str(tmp_path), "--index", str(tmp_path / "own.json")],
        capture_output=True, text=True, timeout=300)
    assert own.returncode == 0, own.stderr
    with open(tmp_path / "own.json") as f:
        assert json.load(f)["keep_freed_memory"] == {"workers": 1, "of": 1}
    assert "MALLOC_TRIM_THRESHOLD_" not in own.stderr
    lines = []
    given = distributed.run("normals", path, str(tmp_path / "given.ply"), client=dask_client,
                            tile_points=n // 4, work_dir=str(tmp_path), log=lines.append)
    workers = len(dask_client.scheduler_info()["workers"])
    assert given["keep_freed_memory"] == {"workers": 0, "of": workers}
    assert any("docs/cluster.md" in line for line in lines)
    assert (tmp_path / "own.ply").read_bytes() == (tmp_path / "given.ply").read_bytes()
    assert distributed.machine.keeps_freed_memory(distributed.machine.KEEP_FREED_MEMORY)
    assert not distributed.machine.keeps_freed_memory({"MALLOC_TRIM_THRESHOLD_": "65536"})


def test_the_partition_bench_runs_and_refuses_bad_input(tmp_path):
    """bench/distributed/partition.py (the partition stage alone, several processes at once):
    one round on a small cloud prints each process's chunks; a missing input exits with 2."""
    script = os.path.join(os.path.dirname(__file__), "..", "..", "bench", "distributed",
                          "partition.py")
    rng = np.random.default_rng(4)
    path = tmp_path / "cloud.ply"
    pointfan.write(str(path), pointfan.Cloud(rng.random((30_000, 3))))
    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(pointfan.__file__)))
    done = subprocess.run([sys.executable, script, str(path), "--tiles", "3", "--chunk-points",
                           "7000", "--rounds", "1", "--work-dir", str(tmp_path / "work")],
                          env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "worker 0" in done.stdout and "(3 chunks)" in done.stdout  # chunks 0, 2, 4 of 5
    assert "(2 chunks)" in done.stdout
    assert not (tmp_path / "work").exists()
    missing = subprocess.run([sys.executable, script, str(tmp_path / "none.ply"), "--tiles", "3"],
                             env=env, capture_output=True, text=True, timeout=60)
    assert missing.returncode == 2 and "no such file" in missing.stderr
