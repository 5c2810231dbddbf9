"""Tiled processing of large point clouds on Dask distributed.

Usage::

    /usr/bin/python3 -m pointfan.distributed OP IN --out OUT [--scheduler ADDRESS] [--tile-points N]
        [--workers N] [--work-dir DIR] [--k 8] ...

OP is ``normals``, ``fans``, ``smooth`` or ``reduce``. Without ``--scheduler`` a LocalCluster
is started on this machine (processes, one thread per worker, ``--memory-limit`` each). A
worker whose machine has more cores than Dask threads runs each tile's C++ work on its share of
them (``tile_threads`` in the JSON index).

The stages (each a set of Dask tasks; data goes through files in the work folder, which must be
a shared file system on a cluster, and only small summaries through the scheduler):

1. *scan*: every worker reads a byte range of the binary PLY input (fixed record size from the
   header), returns its bounding box, a uniform sample of its points and, for a few hundred
   query points spread over the file, the distances to their nearest points in the chunk
   (exact, without a kd-tree over the chunk: pointcloud/query_distances.h).
2. The client merges these: a kd split of the sample into tiles of about ``--tile-points`` own
   points each, the exact k-th and k'-th neighbour distances of the query points, and from
   their 99 % quantile the halo the operator needs (:func:`pointfan.tiling.halo_width`).
3. *partition*: every chunk writes its points sorted by tile (own and halo copies) as raw
   records, one C++ pass (``tile_partition``): an own point's index in the chunk and its
   position (and normal, colour), a halo copy's also its owner and its rank among the chunk's
   points of the same owner; there are at least as many chunks as workers.
4. *tiles*: every tile gathers its points (``tile_gather``: its block of every chunk's file,
   merged in order, so sorted by global index without a sort) and runs one C++ call on
   them (python/src/tiles.cpp; for normals and fans ``pointcloud/tile_pipeline.h``, the
   pipeline of ``pointfan fans``: Morton order, the k' candidates of every tile point, rings
   only where they can reach the own points, MST orientation over those, deduplicated fans:
   the paper's fans, as `pointfan fans --triangles all` makes them),
   with as many threads as the worker's machine has cores per Dask thread. The k'-th candidate
   distances say whether the halo held every neighbourhood the own points depend on; a tile
   that fails is run again with twice the halo, read straight from the input, up to three
   times, then refused. A tile keeps compact results: per own point, in index order, its
   normal and piece label (normals, fans) or its position (smooth); its halo points with exact
   normals, with their rows in their owners' results; its triangles as the output's face
   records, grouped by piece; its kept points (reduce).
5. *orientation* (normals, fans): each tile's normals are MST-oriented inside the tile; every
   tile compares its normals on the halo points whose neighbourhoods it has exactly with their
   owners' normals, and the client solves the small global problem: a maximum spanning tree
   over the graph of (tile, connected component) pieces weighted by |agreements -
   disagreements|, whose root is the piece holding the highest point (seeded +z, as on one
   machine), and flips whole pieces. No spanning tree over all points is built.
6. *write*: the workers write one binary PLY file, under a temporary name then renamed:
   vertices at their global index, one task per chunk writing one contiguous block (positions
   and colours read from the same byte range of the input, normals or smoothed positions from
   each tile's contiguous rows for that chunk, flipped per piece); reduced points one task per
   tile. The faces (fans) do not wait for this stage: as soon as every tile before a tile is
   done, its face offset in the output is known, and a task (ahead of the tiles still queued)
   copies its face records there by the kernel (``os.copy_file_range``) while they are still in
   the page cache, starts their write-back and deletes the records, so that they never reach
   the disk themselves and the disk writes the faces while the tiles compute; the header is
   written last, its length fixed in advance (the face count's digits padded in its comment
   line). After the orientation, the runs of flipped pieces are turned in place (from a copy of
   the originals, so that a task run again gives the same bytes). Where the kernel gives its
   free pages back to a host (``tiling.direct_writes``; ``POINTFAN_DIRECT_WRITES=0|1``
   overrides), a chunk's vertex block goes past the page cache (O_DIRECT) but for its
   unaligned first and last page: there every fresh page-cache page costs a fault in the host.
   Every write task starts the write-back of what it wrote and drops those pages from the page
   cache without waiting for the disk; the driver's fdatasync of the output at the end waits for the rest (the output,
   faces included, is on the disk before it is renamed into place, and the stage is charged
   what the disk has still to write).

Smoothing runs ``2 * iterations`` Jacobi steps (``iterations`` for laplace) with neighbourhoods
computed once, over a halo wide enough for all steps (no exchange between iterations), and
writes positions (and colours) without normals; a tile makes rings for, and moves, only the
points within S - 1 ring hops of its own points (S steps), which is all its own points read.
Reduction runs on all points of a tile (the halo thins out with the own points, as it would on
one machine) until round(keep * own) own points are left; only own points are output, so a tile never removes a point it does not own
and tiles stay independent. Its output lists the kept points tile by tile.

Next to OUT a JSON index (``--index``, default OUT with the suffix .json) records the tiles, the
counts, halo sizes, the seconds per stage and, per stage, the tasks' wall and CPU seconds
(``stages.tiles.task_seconds_sum`` is the tile stage's worker-seconds; each tile's
``cpp_seconds`` and ``python_seconds`` break it down; ``stages.copy_faces`` are the face copies,
which run during the tiles stage and have no seconds of their own).

On a cluster (``--scheduler``, docs/cluster.md) every worker is checked before the first task:
one that cannot import pointfan, or does not see the input, the work folder or the output's
folder, stops the run with a ClusterError naming it (the CLI: one line, exit 1). Paths are made
absolute for the workers. The tasks of a worker that dies are run again on the others (every
task writes under a temporary name and renames); a run left without workers for WORKER_WAIT
seconds stops. SIGTERM and SIGHUP stop the CLI as Ctrl-C does (exit 143, 129); a failure or a
stop leaves neither the output nor the work folder behind.
"""

import argparse
import contextlib
import json
import math
import os
import resource
import shutil
import signal
import socket
import sys
import tempfile
import threading
import time
import uuid

import numpy as np

from . import DEFAULT_ITERATIONS, DEFAULT_K, DEFAULT_MAX_ANGLE_DEG, TAUBIN_LAMBDA, TAUBIN_MU
from . import machine, tiling
from .tiling import TilingError

#: Query points whose exact neighbour distances size the halo.
HALO_QUERIES = 512
#: Sample points per tile for the kd split (plus a floor for small runs).
SAMPLE_PER_TILE = 2000
SAMPLE_FLOOR = 20000
#: Times a tile whose verification failed is run again, each with twice the halo.
MAX_RETRIES = 3

#: Seconds to wait for the scheduler to answer (--scheduler), for a first worker to join, and
#: for a worker to come back when none is left during a run.
CONNECT_TIMEOUT = 20
WORKER_WAIT = 60
#: Seconds between two looks at the cluster while a stage runs (is any worker left?).
WATCH_SECONDS = 1
#: Seconds to wait for the dashboard page to answer before saying there is none.
DASHBOARD_TIMEOUT = 2

#: Face records of the output: a vertex count (3) and three int32 vertex indices.
_FACE_DTYPE = np.dtype([("n", "u1"), ("v", "<i4", (3,))])
#: Bytes copied per os.copy_file_range call when a tile's faces go into the output.
_COPY_BLOCK = 1 << 26


class ClusterError(RuntimeError):
    """The cluster cannot run the job: the scheduler does not answer, no worker joins, a worker
    cannot import the pointfan module or does not see the input or the work folder (the CLI:
    one line, exit 1)."""


def _tile_path(folder, t, name):
    return os.path.join(folder, f"tile-{t:06d}-{name}")


def _candidates(k, candidates):
    return candidates if candidates > 0 else 3 * k


def _atomic_save(path, **arrays):
    tmp = f"{path}.{uuid.uuid4().hex}.tmp.npz"
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def _atomic_npy(path, array):
    tmp = f"{path}.{uuid.uuid4().hex}.tmp.npy"
    np.save(tmp, array)
    os.replace(tmp, path)


def _task_info(start, cpu_start=None):
    """What every task returns about itself: its wall seconds since `start` (perf_counter), its
    CPU seconds since `cpu_start` (process_time, all threads of the worker process: on a loaded
    machine the figure that says what the work cost), where it ran and the peak memory."""
    return {"seconds": time.perf_counter() - start,
            "cpu_seconds": time.process_time() - cpu_start if cpu_start is not None else 0.0,
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "max_rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}


def _task_threads(params):
    """Threads of this task's C++ work: the cores of this machine shared among the Dask threads
    of the workers on it (measured by the workers' check before the first task)."""
    return int(params["threads"].get(socket.gethostname(), 1))


# ---------------------------------------------------------------------------------------------
# Tasks (run on the workers).


def _scan_chunk(chunk, layout, queries, k_plus, sample_fraction, seed):
    import pointfan

    start_time, cpu_start = time.perf_counter(), time.process_time()
    start, count = chunk
    positions, _, _ = tiling.read_columns(layout, start, count)
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    # NaN and infinities reach the box: only then is the chunk searched for the vertex to name.
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        tiling.check_finite(positions, start, layout.path)
    rng = np.random.default_rng([seed, start])
    take = rng.random(count) < sample_fraction
    distances = pointfan.nearest_distances(positions, queries, k_plus, threads=1)
    info = _task_info(start_time, cpu_start)
    info.update(lo=lo, hi=hi, sample=positions[take], distances=distances)
    return info


def _record_dtype(layout):
    # rank: the point's place among the points of its chunk owned by the same tile; with the
    # own counts per chunk and tile (the partition's) it gives the point's row in its owner's
    # results without a global index on disk.
    fields = [("id", "<i8"), ("owner", "<i4"), ("rank", "<u4"), ("pos", "<f8", (3,))]
    if layout.has_normals:
        fields.append(("normal", "<f4", (3,)))
    if layout.has_colors:
        fields.append(("color", "<f4", (3,)))
    return np.dtype(fields)


def _records(layout, start, members, owner, rank, positions, normals, colors):
    """The records of the chunk's points `members` (indices into the chunk's arrays, the chunk
    starting at vertex `start`), assembled by the core in one pass."""
    import pointfan._pointfan as core

    raw = core.tile_records(start, members, owner, rank, positions,
                            normals=normals if layout.has_normals else None,
                            colors=colors if layout.has_colors else None)
    return raw.view(_record_dtype(layout))


def _partition_chunk(chunk, index, layout, tiles, halo, folder):
    """Writes the chunk's points sorted by tile (each tile's own points, then its halo copies)
    as raw records; returns the counts per tile and each tile's byte range in the file."""
    start_time, cpu_start = time.perf_counter(), time.process_time()
    start, count = chunk
    ext_lo, ext_hi = tiling.extended_boxes(tiles, halo)
    # Raw records (no header to parse): a tile reads its block of every chunk's file. The core
    # reads the chunk itself, into memory the worker keeps from chunk to chunk.
    path = _part_path(folder, index)
    tmp = f"{path}.{uuid.uuid4().hex}.tmp"
    part = tiling.partition_range(layout, start, count, tiles, ext_lo, ext_hi, tmp,
                                  direct=tiling.direct_writes())
    os.replace(tmp, path)
    info = _task_info(start_time, cpu_start)
    info["counts"] = part["counts"]
    info["offsets"] = part["bytes"]
    return info


def _part_path(folder, index):
    return os.path.join(folder, f"part-{index:06d}-records.bin")


def _gather_partitions(t, layout, tables, folder):
    """Tile t's points from every chunk's partition file, sorted by global index (records of
    _record_dtype), by the core (tile_gather: the chunks' blocks merged in order)."""
    import pointfan._pointfan as core

    parts = tables["parts"]
    chunks = len(parts)
    raw = core.tile_gather(t, [_part_path(folder, c) for c in range(chunks)],
                           np.arange(chunks, dtype=np.int64) * tables["chunk_points"],
                           parts[:, t:t + 2], tables["own_counts"][:, t],
                           normals=layout.has_normals, colors=layout.has_colors,
                           direct=tiling.direct_writes())
    return raw.view(_record_dtype(layout))


def _gather_direct(t, layout, chunk_list, tiles, ext_lo, ext_hi):
    """A tile's points within (ext_lo, ext_hi) read straight from the input (a retry with a
    halo wider than the partition's)."""
    import pointfan._pointfan as core

    parts = []
    for start, count in chunk_list:
        positions, normals, colors = tiling.read_columns(layout, start, count)
        # Owner and rank as the partition gives them (the copies found here are not used).
        part = core.tile_partition(positions, tiles.nodes, tiles.lo, tiles.hi)
        owner, rank = part["owner"], part["rank"]
        inside = np.flatnonzero(tiling.in_box(positions, ext_lo, ext_hi))
        parts.append(_records(layout, start, inside, owner, rank, positions, normals, colors))
    data = np.concatenate(parts)
    return data[np.argsort(data["id"], kind="stable")]


def _run_operator(op, data, own, ext_lo, ext_hi, own_lo, own_hi, params):
    import pointfan._pointfan as core

    positions = np.ascontiguousarray(data["pos"])
    common = dict(ext_lo=ext_lo.tolist(), ext_hi=ext_hi.tolist(), own_lo=own_lo.tolist(),
                  own_hi=own_hi.tolist(), threads=_task_threads(params))
    if op == "normals":
        return core.tile_normals(positions, own, k=params["k"], candidates=params["candidates"],
                                 max_angle_deg=params["max_angle_deg"], **common)
    if op == "fans":
        if len(data) and int(data["id"][-1]) >= 2 ** 31:
            raise TilingError(f"{len(data)} points: a PLY face list indexes at most 2^31 "
                              "vertices")
        return core.tile_fans(positions, own, k=params["k"], candidates=params["candidates"],
                              max_angle_deg=params["max_angle_deg"], ids=data["id"], **common)
    if op == "smooth":
        return core.tile_smooth(positions, own, operator=params["operator"],
                                iterations=params["iterations"], lambda_=params["lambda_"],
                                mu=params["mu"], k=params["k"], candidates=params["candidates"],
                                max_angle_deg=params["max_angle_deg"],
                                boundary=params["boundary"], **common)
    if op == "reduce":
        names = data.dtype.names
        return core.tile_reduce(
            positions, own,
            normals=np.ascontiguousarray(data["normal"]) if "normal" in names else None,
            colors=np.ascontiguousarray(data["color"]) if "color" in names else None,
            keep=params["keep"], weights=params["weights"], k=params["k"],
            max_angle_deg=params["max_angle_deg"], **common)
    raise TilingError(f"operator '{op}' is not one of normals, fans, smooth, reduce")


def _empty_result(op):
    empty3 = np.empty((0, 3), dtype=np.float32)
    empty = np.empty(0, dtype=np.int32)
    return {"halo_failures": 0, "seconds": {}, "normals": empty3, "labels": empty,
            "exact": empty.astype(np.uint8), "computed": empty.astype(np.uint8),
            "components": 0, "boundary": empty.astype(np.uint8),
            "triangles": np.empty((0, 3), dtype=np.uint32), "triangles_before_dedup": 0,
            "faces": np.empty(0, dtype=np.uint8), "face_runs": [],
            "piece_top": np.empty(0),
            "positions": empty3.astype(np.float64), "kept": empty.astype(np.uint32)}


def _global_rows(data, selection, tables):
    """Rows of the points `selection` of a tile's data in their owners' results: the owner's
    own points before this chunk plus the point's rank in the chunk."""
    ids, owner = data["id"][selection], data["owner"][selection]
    chunk = ids // tables["chunk_points"]
    return tables["own_before"][chunk, owner] + data["rank"][selection].astype(np.int64)


def _process_tile(t, op, layout, chunk_list, tiles, halo, folder, params, tables):
    """Runs one tile and writes its results, compactly, for the later stages: per own point
    (in index order) its normal and piece label (normals, fans) or its position (smooth); the
    shared halo points' normals with their rows in their owners' results; the triangles as the
    output's face records (global int32 indices) grouped by piece; the kept points (reduce)."""
    start_time, cpu_start = time.perf_counter(), time.process_time()
    own_lo, own_hi = tiles.lo[t], tiles.hi[t]
    width = float(halo[t])
    data = _gather_partitions(t, layout, tables, folder)
    gathered = time.perf_counter()
    retries = 0
    while len(data):
        own = data["owner"] == t
        ext_lo, ext_hi = own_lo - width, own_hi + width
        result = _run_operator(op, data, own, ext_lo, ext_hi, own_lo, own_hi, params)
        if result["halo_failures"] == 0:
            break
        if retries == MAX_RETRIES:
            raise TilingError(
                f"tile {t}: {result['halo_failures']} own points have neighbourhoods reaching "
                f"beyond a halo of {width:.6g} even after {MAX_RETRIES} widenings; use larger "
                "tiles (--tile-points)")
        retries += 1
        width *= 2.0
        data = _gather_direct(t, layout, chunk_list, tiles, own_lo - width, own_hi + width)

    if not len(data):
        # A cell the sample put no point in: nothing to compute, an empty fragment.
        own = np.zeros(0, dtype=bool)
        result = _empty_result(op)
    computed_at = time.perf_counter()
    ids = data["id"]
    own_idx = np.flatnonzero(own)
    summary = {"tile": t, "own": int(len(own_idx)), "halo_points": int(len(ids) - len(own_idx)),
               "halo_width": width, "retries": retries, "cpp_seconds": result["seconds"]}
    arrays = {}
    if op in ("normals", "fans"):
        normals, labels = result["normals"], result["labels"]
        own_labels = labels[own_idx]
        _atomic_npy(_tile_path(folder, t, "normals.npy"), normals[own_idx])
        _atomic_npy(_tile_path(folder, t, "labels.npy"), own_labels)
        top = result["piece_top"]
        summary["pieces"] = {int(label): float(top[label])
                             for label in np.flatnonzero(np.isfinite(top))}
        summary["components"] = int(result["components"])
        shared = np.flatnonzero(~own & (result["exact"] != 0) & (result["computed"] != 0))
        arrays.update(halo_owner=data["owner"][shared],
                      halo_rows=_global_rows(data, shared, tables),
                      halo_normals=normals[shared], halo_labels=labels[shared])
        if op == "fans":
            tri = result["triangles"]
            path = _tile_path(folder, t, "faces.bin")
            tmp = f"{path}.{uuid.uuid4().hex}.tmp"
            result["faces"].tofile(tmp)
            os.replace(tmp, path)
            summary["face_runs"] = [(int(a), int(b)) for a, b in result["face_runs"]]
            summary["triangles"] = int(len(tri))
            summary["triangles_before_dedup"] = int(result["triangles_before_dedup"])
            summary["boundary_points"] = int(np.count_nonzero(result["boundary"][own_idx]))
    elif op == "smooth":
        moved = result["positions"][own_idx]
        before = data["pos"][own_idx]
        summary["displacement_sum"] = float(np.linalg.norm(moved - before, axis=1).sum())
        _atomic_npy(_tile_path(folder, t, "positions.npy"), moved)
    elif op == "reduce":
        kept = result["kept"].astype(np.int64)
        summary["kept"] = int(len(kept))
        arrays["positions"] = data["pos"][kept]
        if "normal" in data.dtype.names:
            arrays["normals"] = data["normal"][kept]
        if "color" in data.dtype.names:
            arrays["colors"] = data["color"][kept]
    # Written last: the tile's results are complete once it exists.
    _atomic_save(_tile_path(folder, t, "done.npz"), **arrays)
    summary.update(_task_info(start_time, cpu_start))
    summary["python_seconds"] = {"gather": gathered - start_time,
                                 "compute": computed_at - gathered,
                                 "results": time.perf_counter() - computed_at}
    return summary


def _compare_tiles(group, folder):
    """Agreement of the normals of the tiles `group` with their owners' on the shared exact
    points: [(t, label_t, owner, label_owner, agree, disagree)]. One task compares a group of
    neighbouring tiles (consecutive in the kd split's order) and reads each owner's results once
    for all of them: read per tile, an owner's normals and labels (16 bytes a point of the
    owner) were read by each of its up to 8 neighbours, 3 ms a neighbour at 10^6 points a tile,
    so that a tile cost what its neighbours' count says, not what its halo holds (12.1x from
    10^7 to 10^8 points, where the tiles have more neighbours)."""
    start_time, cpu_start = time.perf_counter(), time.process_time()
    results = {}

    def owner_results(u):
        if u not in results:
            results[u] = (np.load(_tile_path(folder, u, "normals.npy"), mmap_mode="r"),
                          np.load(_tile_path(folder, u, "labels.npy"), mmap_mode="r"))
        return results[u]

    edges = []
    for t in group:
        with np.load(_tile_path(folder, t, "done.npz")) as f:
            owners, rows = f["halo_owner"], f["halo_rows"]
            normals, labels = f["halo_normals"], f["halo_labels"]
        for u in np.unique(owners):
            sel = owners == u
            unormals, ulabels = owner_results(int(u))
            at = rows[sel]
            dots = np.einsum("ij,ij->i", normals[sel], unormals[at])
            la, lb = labels[sel], np.asarray(ulabels[at])
            for a, b in set(zip(la.tolist(), lb.tolist())):
                m = (la == a) & (lb == b)
                edges.append((t, a, int(u), b, int(np.count_nonzero(dots[m] > 0)),
                              int(np.count_nonzero(dots[m] < 0))))
    info = _task_info(start_time, cpu_start)
    info["edges"] = edges
    return info


def _compare_groups(order, n_workers):
    """The tiles `order` in groups for _compare_tiles: consecutive in the kd split's order (so
    neighbours), two groups a worker (a short stage: few tasks, still both workers busy)."""
    size = max(1, math.ceil(len(order) / (2 * max(1, n_workers))))
    return [order[i:i + size] for i in range(0, len(order), size)]


def _write_back(fd, offset, length):
    """Starts the write-back of the open file's byte range offset .. offset + length - 1 and
    drops what of it is clean already from the page cache (posix_fadvise DONTNEED: dirty pages
    are queued for the disk, not waited for). Every write task ends with it, so that the disk
    writes while the workers go on computing (a task waiting for its own fdatasync left its
    core idle for the disk's time); the driver's one fdatasync of the output at the end of the
    stage waits for what is left. The output is renamed into place only after that (a temporary
    renamed before its data reached the disk can be an empty file after a crash), and the stage
    is charged the disk's time at every size, not only once the dirty pages pass the kernel's
    limits: without the fdatasync 10^7 points' 1.1 GB of output stayed in the page cache after
    the stage and 10^8 points' 11 GB did not, so the stage grew 24.6x for 10 times the points.
    Dropping the written range keeps the cache for what the other tasks still read (the input's
    positions, the tiles' normals and faces)."""
    with contextlib.suppress(OSError, AttributeError):
        os.posix_fadvise(fd, offset, length, os.POSIX_FADV_DONTNEED)


def _vertex_bytes(out_layout, first, count):
    """(offset, length) in the output of vertices first .. first + count - 1."""
    return out_layout.offset + first * out_layout.record_size, count * out_layout.record_size


def _write_back_vertices(out_layout, first, count):
    fd = os.open(out_layout.path, os.O_WRONLY)
    try:
        _write_back(fd, *_vertex_bytes(out_layout, first, count))
    finally:
        os.close(fd)


def _write_rows(out_layout, first, rows):
    """rows as vertices first .. first + len(rows) - 1 of the output, in one write of their
    byte range (out_layout: the layout of the output's header, read back by the core)."""
    if len(rows) == 0:
        return
    tiling.write_records(out_layout, first, rows)


def _fill_rows(rows, positions, normals, colors):
    for a, name in enumerate("xyz"):
        rows[name] = positions[:, a]
    if normals is not None and "nx" in rows.dtype.names:
        for a, name in enumerate(("nx", "ny", "nz")):
            rows[name] = normals[:, a]
    if "red" in rows.dtype.names:
        rgb = np.clip(np.rint(colors * 255.0), 0, 255).astype(np.uint8)
        for a, name in enumerate(("red", "green", "blue")):
            rows[name] = rgb[:, a]


def _write_vertex_range(chunk, index, layout, tiles, flips, op, folder, out_layout,
                        vertex_dtype, tables):
    """Vertices first .. first + count - 1 of the output (which keeps the input's order) as one
    contiguous block: positions and colours read from the same range of the input, the
    normals (or smoothed positions) from each tile's rows for this chunk, a contiguous run of
    its results (the chunk's own points of a tile follow its own points of the chunks before),
    assembled and written by the core in one pass (``tile_vertices``).

    Written per range of the output, not per tile: a tile's points are scattered over the whole
    vertex array, so writes per tile touch every page of it once per tile."""
    import pointfan._pointfan as core

    start_time, cpu_start = time.perf_counter(), time.process_time()
    first, count = chunk
    column = "positions" if op == "smooth" else "normals"
    present = tables["own_counts"][index] > 0
    values = [np.load(_tile_path(folder, t, f"{column}.npy"), mmap_mode="r") if present[t]
              else None for t in range(len(tiles))]
    labels = [np.load(_tile_path(folder, t, "labels.npy"), mmap_mode="r")
              if present[t] and op in ("normals", "fans") and flips.get(t) else None
              for t in range(len(tiles))]
    direct = tiling.direct_writes()
    # The core reads the chunk's positions and colours itself, into memory the worker keeps.
    with tiling._as_tiling_error():
        core.tile_vertices_range(out_layout.path, _vertex_bytes(out_layout, first, count)[0],
                                 layout, first, count, "red" in vertex_dtype.names, tiles.nodes,
                                 values, tables["own_before"][index], labels,
                                 [list(flips.get(t, ())) for t in range(len(tiles))],
                                 vertex_dtype.itemsize, direct=direct)
    _write_back_vertices(out_layout, first, count)
    info = _task_info(start_time, cpu_start)
    info["direct"] = direct
    return info


def _copy_range(source, destination, at, length, offset):
    """Bytes at .. at + length - 1 of the open file `source` into the open file `destination`
    at `offset` (file descriptors), copied by the kernel where it can."""
    done = 0
    try:
        while done < length:
            n = os.copy_file_range(source, destination, min(_COPY_BLOCK, length - done),
                                   at + done, offset + done)
            if n == 0:
                break
            done += n
    except OSError:
        pass  # a file system without it: the rest by reads and writes
    while done < length:
        block = os.pread(source, min(_COPY_BLOCK, length - done), at + done)
        if not block:
            raise TilingError(f"{source}: shorter than its {length} bytes of faces")
        os.pwrite(destination, block, offset + done)
        done += len(block)


def _write_tile(t, vertex_offset, folder, out_layout, vertex_dtype):
    """A reduced tile's kept points: the contiguous block of the output's vertices from
    vertex_offset (the output lists them tile by tile)."""
    start_time, cpu_start = time.perf_counter(), time.process_time()
    with np.load(_tile_path(folder, t, "done.npz")) as f:
        arrays = {name: f[name] for name in f.files}
    rows = np.empty(len(arrays["positions"]), dtype=vertex_dtype)
    _fill_rows(rows, arrays["positions"], arrays.get("normals"), arrays.get("colors"))
    _write_rows(out_layout, vertex_offset, rows)
    _write_back_vertices(out_layout, vertex_offset, len(rows))
    return _task_info(start_time, cpu_start)


def _face_start(out_layout, face_offset):
    """Byte offset in the output of face record `face_offset` (the faces follow the vertex
    records; every face of the output is a triangle record)."""
    return (out_layout.offset + out_layout.count * out_layout.record_size +
            face_offset * _FACE_DTYPE.itemsize)


def _copy_faces(t, face_offset, triangles, folder, out_layout, keep_work=False):
    """Tile t's face records into the output from face `face_offset`, as the tile wrote them
    (the runs of the pieces the orientation flips are turned later, _flip_faces). Runs as soon
    as the tiles before t are done, while the records are still in the page cache: their
    write-back is started here but not waited for (this worker has tiles to compute; the write
    stage's fdatasync waits for what is left), and the records are deleted, their pages before
    they reach the disk. A marker written before says so to a run of this task again (its worker
    died after the copy)."""
    start_time, cpu_start = time.perf_counter(), time.process_time()
    copied = _tile_path(folder, t, "faces.copied")
    if triangles == 0 or os.path.exists(copied):
        return _task_info(start_time, cpu_start)
    start, length = _face_start(out_layout, face_offset), triangles * _FACE_DTYPE.itemsize
    source = os.open(_tile_path(folder, t, "faces.bin"), os.O_RDONLY)
    try:
        destination = os.open(out_layout.path, os.O_WRONLY)
        try:
            _copy_range(source, destination, 0, length, start)
            _write_back(destination, start, length)
        finally:
            os.close(destination)
    finally:
        os.close(source)
    if not keep_work:
        open(copied, "wb").close()
        os.remove(_tile_path(folder, t, "faces.bin"))
    return _task_info(start_time, cpu_start)


def _flip_faces(t, face_offset, flips, face_runs, folder, out_layout):
    """Turns, in the output, tile t's face runs of the flipped pieces `flips` (labels), copied
    there unturned by _copy_faces. The originals of those runs are saved first (under a
    temporary name, then renamed) and the turned records always made from them, so that a run of
    this task again (its worker died) gives the same bytes, never turns them back."""
    start_time, cpu_start = time.perf_counter(), time.process_time()
    size, flips = _FACE_DTYPE.itemsize, set(flips)
    runs, done = [], 0
    for label, n in face_runs:
        if label in flips and n:
            runs.append((done, n))
        done += n
    if runs:
        saved = _tile_path(folder, t, "faces.unturned.npy")
        fd = os.open(out_layout.path, os.O_RDWR)
        try:
            if not os.path.exists(saved):
                blocks = [np.frombuffer(os.pread(fd, n * size, _face_start(out_layout,
                                                                          face_offset + at)),
                                        dtype=_FACE_DTYPE) for at, n in runs]
                _atomic_npy(saved, np.concatenate(blocks))
            originals = np.load(saved)
            used = 0
            for at, n in runs:
                block = originals[used:used + n].copy()
                used += n
                block["v"] = block["v"][:, [0, 2, 1]]
                os.pwrite(fd, block.tobytes(), _face_start(out_layout, face_offset + at))
            _write_back(fd, _face_start(out_layout, face_offset), done * size)
        finally:
            os.close(fd)
    return _task_info(start_time, cpu_start)


class _FaceCopier:
    """During the tiles stage (fans): as tiles finish, the copies of the face records of every
    tile whose predecessors are all done (its face offset is then known), submitted ahead of
    the tiles still waiting (priority)."""

    def __init__(self, client, folder, out_layout, keep_work, run_key):
        self.client, self.folder, self.out_layout = client, folder, out_layout
        self.keep_work, self.run_key = keep_work, run_key
        self.triangles, self.offsets, self.futures = {}, [0], []

    def complete(self, summaries):
        """After the tiles stage: the counts of the tiles finished() did not see from their
        summaries, and the copies still to submit."""
        for s in summaries:
            self.triangles.setdefault(s["tile"], int(s.get("triangles", 0)))
        self._submit()

    def finished(self, t):
        """Tile t is done: its triangle count from the size of its face records (written
        before the tile's task returned); False while they are not to be seen."""
        try:
            size = os.path.getsize(_tile_path(self.folder, t, "faces.bin"))
        except OSError:
            return False
        if size % _FACE_DTYPE.itemsize:
            return False
        self.triangles[t] = size // _FACE_DTYPE.itemsize
        self._submit()
        return True

    def _submit(self):
        while len(self.offsets) - 1 in self.triangles:
            u = len(self.offsets) - 1
            self.futures.append(self.client.submit(
                _copy_faces, u, self.offsets[-1], self.triangles[u], folder=self.folder,
                out_layout=self.out_layout, keep_work=self.keep_work, priority=10,
                key=f"copy-faces-{self.run_key}-{u}"))
            self.offsets.append(self.offsets[-1] + self.triangles[u])


# ---------------------------------------------------------------------------------------------
# The client side.


def _solve_orientation(summaries, edges):
    """Flips per tile: {tile: set(labels)} from the pieces' agreement graph (module docs)."""
    nodes = {}
    for s in summaries:
        for label, z in s["pieces"].items():
            nodes[(s["tile"], int(label))] = z
    weights = {}
    for t, a, u, b, agree, disagree in edges:
        key = tuple(sorted([(t, int(a)), (u, int(b))]))
        w = weights.setdefault(key, [0, 0])
        w[0] += agree
        w[1] += disagree
        for node in key:
            nodes.setdefault(node, -math.inf)
    parent = {n: n for n in nodes}

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    tree = {n: [] for n in nodes}
    for key, (agree, disagree) in sorted(weights.items(), key=lambda kv: -abs(kv[1][0] - kv[1][1])):
        if agree == disagree:
            continue
        a, b = key
        ra, rb = find(a), find(b)
        if ra == rb:
            continue
        parent[ra] = rb
        relation = disagree > agree
        tree[a].append((b, relation))
        tree[b].append((a, relation))
    groups = {}
    for n in nodes:
        groups.setdefault(find(n), []).append(n)
    flip = {}
    for members in groups.values():
        root = max(members, key=lambda n: (nodes[n], -n[0], -n[1]))
        flip[root] = False
        stack = [root]
        while stack:
            n = stack.pop()
            for m, relation in tree[n]:
                if m not in flip:
                    flip[m] = flip[n] != relation
                    stack.append(m)
    result = {}
    for (t, label), f in flip.items():
        if f:
            result.setdefault(t, set()).add(label)
    return result, len(groups)


def _vertex_dtype(op, layout):
    fields = [("x", "<f8"), ("y", "<f8"), ("z", "<f8")]
    if op in ("normals", "fans") or (op == "reduce" and layout.has_normals):
        fields += [("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")]
    if layout.has_colors:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    return np.dtype(fields)


#: Digits reserved for the face count in the header of a fans output: its face records can go
#: into the output before the count is known (written last over a header of the same length).
_FACE_COUNT_DIGITS = 19
_COMMENT = "comment written by pointfan.distributed"


def _ply_header(vertex_dtype, vertices, faces):
    """The output's header, written by the core (pointcloud/ply_header.h) as pointfan.write
    writes one: the vertex properties of vertex_dtype and, unless faces is None, a face list.
    With faces its length does not depend on the face count (below 10^19): the comment line is
    padded with spaces for the digits the count does not use."""
    types = {"<f8": "double", "<f4": "float", "|u1": "uchar"}
    properties = [(name, types[vertex_dtype[name].str]) for name in vertex_dtype.names]
    comment = _COMMENT
    if faces is not None:
        digits = len(str(int(faces)))
        if digits > _FACE_COUNT_DIGITS:
            raise TilingError(f"{faces} faces: more than a PLY header here has room for")
        comment += " " * (_FACE_COUNT_DIGITS - digits)
    return tiling.ply_header(vertices, properties, faces=faces, comments=[comment])


def _wait(client, futures, show, on_finished=None):
    """The results of a stage's futures. The tasks of a worker that dies are run again on the
    others (Dask's default); when none is left for WORKER_WAIT seconds (a worker that cannot
    import pointfan closes as it receives its first task; others run out of memory) the run
    stops with a ClusterError instead of waiting forever. When a task fails, the others are
    cancelled: a shared cluster does not go on with a job that has failed. With on_finished,
    on_finished(i) is called for every future i as soon as it is done, in the order they
    finish, until it returns True (it reads what it needs from the work folder)."""
    import threading

    from distributed import progress, wait

    bar = None
    try:
        with contextlib.redirect_stdout(sys.stderr) if show else contextlib.nullcontext():
            if show:
                bar = threading.Thread(target=progress, args=(futures,), daemon=True)
                bar.start()
            alone_since = None
            reported = set()

            def report():
                # No result is fetched here: one whose worker has just died would be computed
                # again (or the task fail) while the driver waited, and Dask logs such a fetch.
                for i, f in enumerate(futures):
                    if i not in reported and f.status == "finished" and on_finished(i):
                        reported.add(i)

            while True:
                try:
                    if on_finished is None:
                        wait(futures, timeout=WATCH_SECONDS)
                        break
                    pending = [f for f in futures if f.status != "finished"]
                    if not pending:
                        break  # (what on_finished has not taken the caller gets from the results)
                    wait(pending, timeout=WATCH_SECONDS, return_when="FIRST_COMPLETED")
                    report()
                except TimeoutError:
                    pass
                if any(f.status == "error" for f in futures):
                    break  # gather raises it now, not once every other task is done
                if client.scheduler_info().get("workers"):
                    alone_since = None
                    continue
                alone_since = alone_since or time.monotonic()
                if time.monotonic() - alone_since > WORKER_WAIT:
                    raise ClusterError(
                        f"no worker left in the cluster for {WORKER_WAIT} s: see the workers' "
                        "logs (a worker that cannot import pointfan closes when it receives its "
                        f"first task: {_MODULE_HINT})")
            if bar is not None:
                bar.join(WATCH_SECONDS)
                print(file=sys.stderr)
        return client.gather(futures)
    except BaseException as error:
        with contextlib.suppress(Exception):
            client.cancel(futures)
        if type(error).__name__ == "KilledWorker" and hasattr(error, "allowed_failures"):
            last = getattr(error.last_worker, "address", error.last_worker)
            raise ClusterError(
                f"task {error.task}: the workers running it died {error.allowed_failures + 1} "
                f"times (the last one {last}), and Dask gives up on a task then "
                f"(distributed.scheduler.allowed-failures = {error.allowed_failures}): see the "
                "workers' logs (a worker over its --memory-limit is killed)") from None
        raise


# ---------------------------------------------------------------------------------------------
# The cluster: connecting, checking the workers, the dashboard, cleaning up.


def _package_folder():
    """The folder holding this pointfan package: what a worker's PYTHONPATH must hold."""
    return os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


#: What a ClusterError about the module or the folders tells the user to do (docs/cluster.md).
_MODULE_HINT = ("start every dask-worker with PYTHONPATH set to the folder holding the built "
                f"pointfan/ package (here {_package_folder()}) on every machine")
_SHARED_HINT = ("the input, the output's folder and --work-dir must be on a file system that "
                "every machine mounts at the same path")


def _connect(scheduler):
    """A Client of the scheduler at `scheduler` once at least one worker has joined."""
    from distributed import Client

    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as error:
        raise ClusterError(f"{scheduler}: no Dask scheduler answers within {CONNECT_TIMEOUT} s "
                           f"({error})") from None
    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT)
    except TimeoutError:
        client.close()
        raise ClusterError(f"{scheduler}: no worker joined within {WORKER_WAIT} s (start "
                           f"dask-worker {scheduler} on the machines)") from None
    return client


def _worker_probe():
    """The function Client.run sends to every worker to say what it lacks for this job:
    ``probe([(kind, path), ...])`` with kind "file" (must be readable) or "folder" (must be
    writable) returns {"host", "problems": [(what, text)]}, what being "module" or "path".
    Defined inside this function so that it is pickled by value and runs on a worker that
    cannot import pointfan (module-level functions travel by their module's name)."""

    def probe(paths):
        import os
        import socket

        problems = []
        try:
            import pointfan._pointfan  # noqa: F401
        except ImportError as error:
            where = os.environ.get("PYTHONPATH")
            problems.append(("module", f"cannot import {error.name or 'pointfan'} ({error}; "
                                       + (f"PYTHONPATH={where}" if where else "PYTHONPATH unset")
                                       + " there)"))
        for kind, path in paths:
            if kind == "file" and not os.access(path, os.R_OK):
                problems.append(("path", f"cannot read {path}"))
            if kind == "folder" and not (os.path.isdir(path) and os.access(path, os.W_OK)):
                problems.append(("path", f"cannot write in {path}"))
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
            os.cpu_count() or 1)
        # The names of machine.KEEP_FREED_MEMORY, spelt out: this runs where pointfan may not
        # import (it says so above).
        malloc = {name: os.environ.get(name) for name in
                  ("MALLOC_ARENA_MAX", "MALLOC_MMAP_MAX_", "MALLOC_TRIM_THRESHOLD_")}
        return {"host": socket.gethostname(), "cores": cores, "problems": problems,
                "malloc": malloc}

    return probe


def _check_workers(client, paths, facts=None):
    """Raises ClusterError naming every worker that cannot import pointfan or does not see
    `paths` ([(kind, path)] as for _worker_probe), with what to do. Returns the threads each
    machine's tasks may use, {host name: threads}: its cores shared among the Dask threads of
    the workers on it (one worker of one thread on a 16-core machine: 16; one worker per core:
    1). With a dict `facts`, also sets facts["keep_freed_memory"] = {"workers": how many run with
    machine.KEEP_FREED_MEMORY, "of": all}."""
    answers = client.run(_worker_probe(), paths, on_error="return")
    problems, kinds = [], set()
    for address, answer in sorted(answers.items()):
        if isinstance(answer, BaseException):
            problems.append(f"worker {address}: the check failed ({type(answer).__name__}: "
                            f"{answer})")
            continue
        for what, text in answer["problems"]:
            kinds.add(what)
            problems.append(f"worker {address} on {answer['host']} {text}")
    if problems:
        hints = [hint for what, hint in (("module", _MODULE_HINT), ("path", _SHARED_HINT))
                 if what in kinds]
        raise ClusterError("; ".join(problems) + "".join(f": {h}" for h in hints))
    workers = client.scheduler_info().get("workers", {})
    if facts is not None:
        facts["keep_freed_memory"] = {
            "workers": sum(1 for a in answers.values()
                           if machine.keeps_freed_memory(a.get("malloc") or {})),
            "of": len(answers)}
    cores, dask_threads = {}, {}
    for address, answer in answers.items():
        host = answer["host"]
        cores[host] = answer.get("cores", 1)
        dask_threads[host] = dask_threads.get(host, 0) + int(
            workers.get(address, {}).get("nthreads", 1))
    return {host: max(1, cores[host] // max(1, dask_threads[host])) for host in cores}


def _dashboard(client):
    """(link, None) when the scheduler serves its dashboard page at link, else (None, why)."""
    import urllib.request

    try:
        link = client.dashboard_link
    except (AttributeError, KeyError):
        link = None
    if not link:
        return None, "the scheduler runs no dashboard"
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    try:
        with opener.open(link, timeout=DASHBOARD_TIMEOUT) as response:
            page = response.read(4096).decode("utf-8", "replace")
    except (OSError, ValueError):
        return None, f"nothing answers at {link}"
    # Without bokeh the scheduler's web server answers with this one sentence instead.
    if "needs bokeh" in page:
        return None, (f"{link} says the bokeh package is missing where the scheduler runs")
    return link, None


def _remove_folder(folder):
    """Removes the work folder. Renamed first: a task still running on a worker after a
    failure or an interrupt then finds no folder to write into, instead of creating files in
    it while it is being removed."""
    doomed = f"{folder}.removing"
    try:
        os.rename(folder, doomed)
    except OSError:
        doomed = folder
    shutil.rmtree(doomed, ignore_errors=True)


class _Stages:
    def __init__(self):
        self.seconds = {}
        self.tasks = {}

    @contextlib.contextmanager
    def stage(self, name):
        start = time.perf_counter()
        yield
        self.seconds[name] = time.perf_counter() - start

    def record(self, name, infos, workers):
        task_seconds = [i["seconds"] for i in infos]
        wall = self.seconds.get(name, 0.0)
        self.tasks[name] = {
            "tasks": len(infos), "task_seconds_sum": float(sum(task_seconds)),
            "task_cpu_seconds_sum": float(sum(i.get("cpu_seconds", 0.0) for i in infos)),
            "task_seconds_max": float(max(task_seconds)) if task_seconds else 0.0,
            # Wall time the workers were not running tasks of this stage, per task.
            "overhead_per_task": (max(0.0, wall * workers - sum(task_seconds)) / len(infos)
                                  if infos else 0.0),
        }


def run(op, input_path, output_path, *, client=None, scheduler=None, workers=2,
        memory_limit="4GiB", tile_points=1_000_000, chunk_points=2_000_000, work_dir=None,
        keep_work=False, k=DEFAULT_K, candidates=0, max_angle_deg=DEFAULT_MAX_ANGLE_DEG,
        operator="linsen", iterations=DEFAULT_ITERATIONS, lambda_=TAUBIN_LAMBDA, mu=TAUBIN_MU,
        boundary="smooth", keep=0.1, weights=None,
        index_path=None, seed=1, show_progress=None, log=None):
    """Runs OP on IN in tiles and writes OUT and the JSON index; returns the index (a dict).
    Uses `client` when given, else connects to `scheduler`, else starts a LocalCluster of
    `workers` processes with one thread and `memory_limit` each. Raises TilingError (a
    ValueError) or pointfan.InputError for bad input."""
    import pointfan

    total_start = time.perf_counter()
    if op not in ("normals", "fans", "smooth", "reduce"):
        raise TilingError(f"operator '{op}' is not one of normals, fans, smooth, reduce")
    input_path, output_path = os.fspath(input_path), os.fspath(output_path)
    if not output_path.endswith(".ply"):
        raise TilingError(f"{output_path}: the output must be a .ply file")
    out_dir = os.path.dirname(os.path.abspath(output_path))
    if not os.path.isdir(out_dir):
        raise TilingError(f"{output_path}: folder {out_dir} does not exist")
    # The core's rules and words (pointcloud::validate), as the CLI and pointfan.smooth etc.
    # show them; the tiles' halo rests on the neighbourhood rules for every operator.
    pointfan._pointfan.check_neighbourhood_options(k=k, candidates=candidates,
                                                   max_angle_deg=max_angle_deg)
    if op == "smooth":
        pointfan._pointfan.check_smoothing_options(iterations=iterations, lambda_=lambda_, mu=mu,
                                                   k=k, candidates=candidates,
                                                   max_angle_deg=max_angle_deg)
    if op == "reduce":
        pointfan._pointfan.check_reduction_options(keep=keep, k=k, max_angle_deg=max_angle_deg)
    kc = _candidates(k, candidates)
    if tile_points < kc + 1:
        raise TilingError(f"--tile-points {tile_points} is smaller than a neighbourhood: a tile "
                          f"must hold at least k' + 1 = {kc + 1} points (k' = {kc} candidates)")
    if chunk_points < 1:
        raise TilingError(f"--chunk-points {chunk_points}: must be positive")
    if weights is not None:
        pointfan.parse_weights(weights)
    if show_progress is None:
        show_progress = sys.stderr.isatty()
    log = log or (lambda text: None)

    if work_dir and not os.path.isdir(work_dir):
        raise TilingError(f"--work-dir {work_dir}: no such folder")
    base = os.path.abspath(work_dir) if work_dir else out_dir
    folder = tempfile.mkdtemp(prefix="pointfan-work-", dir=base)
    tmp_output = os.path.join(out_dir, f".{os.path.basename(output_path)}.{uuid.uuid4().hex}.tmp")
    cluster = cluster_settings = None
    copier = None
    own_client = client is None
    stages = _Stages()
    try:
        with stages.stage("prepare"):
            # Workers on other machines (and dask-worker processes started in other folders)
            # read and write by absolute paths.
            layout = tiling.ply_layout(os.path.abspath(input_path))
            converted = False
            if layout is None:
                # Not a binary PLY with fixed-size vertices: read here once (ascii PLY, OFF,
                # XYZ, PCD are small formats) and written as one for the workers.
                cloud = pointfan.read(input_path)
                copy = os.path.join(folder, "input.ply")
                pointfan.write(copy, cloud)
                layout = tiling.ply_layout(copy)
                converted = True
            if layout.count == 0:
                raise TilingError(f"{input_path}: has no points")
            chunk_list = tiling.chunk_ranges(layout.count, chunk_points)
            query_ids = tiling.query_indices(layout.count, HALO_QUERIES)
            queries = tiling.read_positions_at(layout, query_ids)
            tiling.check_finite(queries, 0, input_path, indices=query_ids)
            n_tiles = tiling.tile_count(layout.count, tile_points)

        if own_client:
            from distributed import Client, LocalCluster

            if scheduler:
                client = _connect(scheduler)
            else:
                # Workers that keep the memory a tile frees for the next (machine.py says why),
                # for the cluster's whole life: its nannies read the setting when they (re)start
                # a worker.
                cluster_settings = machine.workers_keeping_freed_memory()
                cluster_settings.__enter__()
                cluster = LocalCluster(n_workers=workers, processes=True, threads_per_worker=1,
                                       memory_limit=memory_limit,
                                       dashboard_address=None if not _have_bokeh() else ":0")
                client = Client(cluster)
            link, why = _dashboard(client)
            log(f"dashboard: {link}" if link else f"dashboard: none ({why})")
        worker_facts = {}
        threads = _check_workers(client, [("file", layout.path), ("folder", folder),
                                          ("folder", out_dir)], worker_facts)
        kept = worker_facts.get("keep_freed_memory")
        if kept and kept["workers"] < kept["of"]:
            log(f"{kept['of'] - kept['workers']} of {kept['of']} workers give the memory a tile "
                "frees back to the kernel (Dask's MALLOC_TRIM_THRESHOLD_=65536), so every tile "
                "faults its memory in again; for faster tiles start them after `export "
                + " ".join(f"{k}={v}" for k, v in machine.KEEP_FREED_MEMORY.items())
                + "` (docs/cluster.md)")
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        # At least one chunk per worker, so that the reading stages use all of them.
        chunk_list = tiling.chunk_ranges(
            layout.count, max(1, min(chunk_points, -(-layout.count // n_workers))))
        run_key = uuid.uuid4().hex[:8]

        with stages.stage("scan"):
            sample_fraction = min(1.0, (SAMPLE_FLOOR + SAMPLE_PER_TILE * n_tiles) / layout.count)
            futures = client.map(_scan_chunk, chunk_list, layout=layout, queries=queries,
                                 k_plus=kc + 1, sample_fraction=sample_fraction, seed=seed,
                                 key=[f"scan-{run_key}-{i}" for i in range(len(chunk_list))])
            scans = _wait(client, futures, show_progress)
        stages.record("scan", scans, n_workers)

        with stages.stage("tiling"):
            sample = np.concatenate([s["sample"] for s in scans])
            if len(sample) == 0:
                sample = queries
            tiles = tiling.kd_split(sample, n_tiles)
            distances = tiling.merge_neighbour_distances([s["distances"] for s in scans], kc)
            finite = np.isfinite(distances[:, -1])
            if not finite.any():
                raise TilingError(f"{input_path}: has fewer than {kc + 1} points, fewer than a "
                                  "neighbourhood")
            r_k = float(np.quantile(distances[finite, k - 1], tiling.HALO_QUANTILE))
            r_c = float(np.quantile(distances[finite, kc - 1], tiling.HALO_QUANTILE))
            steps = 0
            if op == "smooth":
                steps = iterations if operator == "laplace" else 2 * iterations
            halo = np.full(len(tiles), tiling.halo_width(op, r_k, r_c, steps))
            bbox_lo = np.min([s["lo"] for s in scans], axis=0)
            bbox_hi = np.max([s["hi"] for s in scans], axis=0)

        with stages.stage("partition"):
            futures = client.map(_partition_chunk, chunk_list, range(len(chunk_list)),
                                 layout=layout, tiles=tiles, halo=halo, folder=folder,
                                 key=[f"partition-{run_key}-{i}" for i in range(len(chunk_list))])
            partitions = _wait(client, futures, show_progress)
        stages.record("partition", partitions, n_workers)

        # Row of each chunk's first own point of each tile in that tile's results.
        own_counts = np.array([p["counts"][:, 0] for p in partitions], dtype=np.int64)
        tables = {"chunk_points": chunk_list[0][1],
                  "own_before": np.cumsum(own_counts, axis=0) - own_counts,
                  "own_counts": own_counts,
                  "parts": np.array([p["offsets"] for p in partitions], dtype=np.int64)}
        params = {"k": k, "candidates": candidates, "max_angle_deg": max_angle_deg,
                  "threads": threads, "operator": operator, "iterations": iterations,
                  "lambda_": lambda_, "mu": mu, "boundary": boundary, "keep": keep,
                  "weights": weights, "output": ("colors",) if layout.has_colors else ()}
        vertex_dtype = _vertex_dtype(op, layout)
        copier = None
        if op == "fans":
            # The output is made now, its header's length fixed (the face count is written last):
            # every tile's faces go into it as soon as the tiles before it are done.
            with open(tmp_output, "wb") as f:
                f.write(_ply_header(vertex_dtype, layout.count, 0))
                f.truncate(f.tell() + layout.count * vertex_dtype.itemsize)
            out_layout = tiling.ply_layout(tmp_output)
            assert out_layout.record_size == vertex_dtype.itemsize, (out_layout, vertex_dtype)
            copier = _FaceCopier(client, folder, out_layout, keep_work, run_key)
        with stages.stage("tiles"):
            order = list(range(len(tiles)))
            futures = client.map(_process_tile, order, op=op, layout=layout,
                                 chunk_list=chunk_list, tiles=tiles, halo=halo, folder=folder,
                                 params=params, tables=tables,
                                 key=[f"tile-{run_key}-{t}" for t in order])
            summaries = _wait(client, futures, show_progress,
                              on_finished=copier.finished if copier else None)
        stages.record("tiles", summaries, n_workers)
        if not keep_work:
            # Every tile has gathered its points (a retry reads the input itself): the partition
            # files go now, not at the end, so that the page cache they hold (40 bytes a point
            # and copy: 4.3 GB at 10^8 points) is free for the results and the output the
            # write stage makes; deleted before being written back, they never reach the disk.
            for i in range(len(chunk_list)):
                with contextlib.suppress(FileNotFoundError):
                    os.remove(_part_path(folder, i))

        flips, groups = {}, None
        if op in ("normals", "fans"):
            with stages.stage("orientation"):
                groups_of_tiles = _compare_groups(order, n_workers)
                futures = client.map(_compare_tiles, groups_of_tiles, folder=folder,
                                     key=[f"compare-{run_key}-{g[0]}" for g in groups_of_tiles])
                compares = _wait(client, futures, show_progress)
                edges = [e for c in compares for e in c["edges"]]
                flips, groups = _solve_orientation(summaries, edges)
            stages.record("orientation", compares, n_workers)

        with stages.stage("write"):
            if op == "reduce":
                counts = [s["kept"] for s in summaries]
            else:
                counts = [s["own"] for s in summaries]
            vertex_count = int(sum(counts)) if op == "reduce" else layout.count
            vertex_offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
            face_counts = [s.get("triangles", 0) for s in summaries]
            face_offsets = np.concatenate([[0], np.cumsum(face_counts)]).astype(np.int64)
            faces = int(face_offsets[-1]) if op == "fans" else None
            header = _ply_header(vertex_dtype, vertex_count, faces)
            size = len(header) + vertex_count * vertex_dtype.itemsize + (
                (faces or 0) * _FACE_DTYPE.itemsize)
            if op != "fans":
                with open(tmp_output, "wb") as f:
                    f.write(header)
                    f.truncate(size)
                out_layout = tiling.ply_layout(tmp_output)
                assert out_layout.record_size == vertex_dtype.itemsize, (out_layout, vertex_dtype)
            futures = []
            if op != "reduce":
                flip_lists = {t: sorted(v) for t, v in flips.items() if v}
                futures += client.map(_write_vertex_range, chunk_list, range(len(chunk_list)),
                                      layout=layout, tiles=tiles, flips=flip_lists, op=op,
                                      folder=folder, out_layout=out_layout,
                                      vertex_dtype=vertex_dtype, tables=tables,
                                      key=[f"write-vertices-{run_key}-{i}"
                                           for i in range(len(chunk_list))])
            if op == "reduce":
                futures += client.map(_write_tile, order, [int(vertex_offsets[t]) for t in order],
                                      folder=folder, out_layout=out_layout,
                                      vertex_dtype=vertex_dtype,
                                      key=[f"write-{run_key}-{t}" for t in order])
            copies = []
            if op == "fans":
                # The last tiles' copies (the others ran during the tiles stage), then the
                # flipped pieces' runs turned in place.
                copier.complete(summaries)
                if [int(x) for x in copier.offsets] != [int(x) for x in face_offsets]:
                    raise ClusterError("the tiles' face records do not hold the triangles their "
                                       "tasks reported (the work folder changed during the run?)")
                copies = _wait(client, copier.futures, show_progress)
                turned = [t for t in order if flips.get(t)]
                futures += client.map(_flip_faces, turned,
                                      [int(face_offsets[t]) for t in turned],
                                      [sorted(flips[t]) for t in turned],
                                      [summaries[t].get("face_runs", []) for t in turned],
                                      folder=folder, out_layout=out_layout,
                                      key=[f"flip-faces-{run_key}-{t}" for t in turned])
            writes = _wait(client, futures, show_progress)
            with open(tmp_output, "r+b") as f:
                if op == "fans":
                    # The header with the face count, as long as the one written before.
                    if len(header) != out_layout.offset:
                        raise AssertionError(f"header of {len(header)} bytes where "
                                             f"{out_layout.offset} were reserved")
                    f.write(header)
                    f.truncate(size)
                f.flush()
                # Everything the tasks wrote (their write-back started) and the header: on
                # the disk before the rename. (On a network file system each worker's close
                # already sent its writes to the server.)
                os.fdatasync(f.fileno())
                with contextlib.suppress(OSError, AttributeError):
                    os.posix_fadvise(f.fileno(), 0, 0, os.POSIX_FADV_DONTNEED)
            os.replace(tmp_output, output_path)
            # The rename itself on the disk too (the folder's entry).
            with contextlib.suppress(OSError):
                folder_fd = os.open(out_dir, os.O_RDONLY)
                try:
                    os.fsync(folder_fd)
                finally:
                    os.close(folder_fd)
        if copies:
            stages.record("copy_faces", copies, n_workers)
        stages.record("write", writes, n_workers)

        seconds = dict(stages.seconds)
        seconds["total"] = time.perf_counter() - total_start
        peak = {}
        for infos in (scans, partitions, summaries, copies, writes):
            for i in infos:
                key = f"{i['host']}:{i['pid']}"
                peak[key] = max(peak.get(key, 0), int(i["max_rss"]))
        index = {
            "op": op, "input": input_path, "output": output_path, "points": layout.count,
            "points_out": vertex_count, "converted_input": converted,
            "chunks": len(chunk_list), "workers": n_workers, "tile_threads": threads,
            "keep_freed_memory": kept, "tile_points": tile_points,
            "k": k, "candidates": kc,
            "bbox_min": bbox_lo.tolist(), "bbox_max": bbox_hi.tolist(),
            "neighbour_radius": {"k": r_k, "candidates": r_c, "quantile": tiling.HALO_QUANTILE,
                                 "queries": int(len(queries))},
            "halo": float(halo[0]), "retries": int(sum(s["retries"] for s in summaries)),
            "tiles": [{key: s[key] for key in ("tile", "own", "halo_points", "halo_width",
                                                "retries", "seconds", "cpu_seconds",
                                                "cpp_seconds",
                                                "python_seconds", "host", "pid")}
                      | {"own_lo": tiles.lo[s["tile"]].tolist(),
                         "own_hi": tiles.hi[s["tile"]].tolist()} for s in summaries],
            "seconds": seconds, "stages": stages.tasks, "peak_rss_per_worker": peak,
            # How the write stage's chunks went to the file: past the page cache (O_DIRECT,
            # tiling.direct_writes) on how many of them.
            "direct_writes": {"chunks": sum(1 for w in writes if w.get("direct")),
                              "of": len(writes)},
        }
        if op == "fans":
            index["triangles"] = int(face_offsets[-1])
            # Every distinct fan triangle (`pointfan fans --triangles all`): the default selection
            # of `pointfan fans` is a greedy pass whose decisions can chain across the cloud, so
            # it is not run per tile.
            index["triangle_set"] = "all"
            index["triangles_before_dedup"] = int(sum(s["triangles_before_dedup"]
                                                      for s in summaries))
            index["boundary_points"] = int(sum(s["boundary_points"] for s in summaries))
        if op in ("normals", "fans"):
            index["orientation_groups"] = groups
            index["flipped_pieces"] = int(sum(len(v) for v in flips.values()))
        if op == "smooth":
            index["iterations"] = iterations
            index["mean_displacement"] = float(sum(s["displacement_sum"] for s in summaries) /
                                               layout.count)
        if op == "reduce":
            index["points_in"] = layout.count
        index_path = index_path or os.path.splitext(output_path)[0] + ".json"
        tmp_index = f"{index_path}.{uuid.uuid4().hex}.tmp"
        with open(tmp_index, "w") as f:
            json.dump(index, f, indent=1)
        os.replace(tmp_index, index_path)
        return index
    finally:
        if copier is not None and copier.futures:
            # A run that failed or was stopped during the tiles stage: no copy left running
            # into the temporary output or reading the work folder removed below.
            with contextlib.suppress(Exception):
                client.cancel(copier.futures)
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp_output)
        if not keep_work:
            _remove_folder(folder)
        if own_client and client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        if cluster_settings is not None:
            cluster_settings.__exit__(None, None, None)


def _have_bokeh():
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None


class _Terminated(BaseException):
    """SIGTERM or SIGHUP arrived (a BaseException, as KeyboardInterrupt: no handler of
    Exception swallows it)."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _raise_terminated(signum, frame):
    # Further signals would interrupt the clean-up: ignored from now on.
    for other in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(other, signal.SIG_IGN)
    raise _Terminated(signum)


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="/usr/bin/python3 -m pointfan.distributed",
        description="Tiled normals, fans, smoothing or reduction of a large point cloud on Dask.")
    parser.add_argument("op", choices=["normals", "fans", "smooth", "reduce"])
    parser.add_argument("input", metavar="IN")
    parser.add_argument("--out", required=True, metavar="OUT", help="output .ply file")
    parser.add_argument("--scheduler", help="address of a running Dask scheduler")
    parser.add_argument("--tile-points", type=int, default=1_000_000,
                        help="own points per tile (default 1000000)")
    parser.add_argument("--chunk-points", type=int, default=2_000_000,
                        help="points per read of the input (default 2000000)")
    parser.add_argument("--workers", type=int, default=2,
                        help="LocalCluster workers when no --scheduler (default 2)")
    parser.add_argument("--memory-limit", default="4GiB", help="per LocalCluster worker")
    parser.add_argument("--work-dir", help="folder for fragments (shared on a cluster)")
    parser.add_argument("--keep-work", action="store_true", help="keep the fragments")
    parser.add_argument("--index", help="JSON index path (default OUT with .json)")
    parser.add_argument("--k", type=int, default=DEFAULT_K)
    parser.add_argument("--candidates", type=int, default=0, help="k' (default 3k)")
    parser.add_argument("--max-angle-deg", type=float, default=DEFAULT_MAX_ANGLE_DEG)
    parser.add_argument("--operator", choices=["linsen", "taubin", "laplace", "geometric"],
                        default="linsen")
    parser.add_argument("--iterations", type=int, default=DEFAULT_ITERATIONS)
    parser.add_argument("--lambda", dest="lambda_", type=float, default=TAUBIN_LAMBDA)
    parser.add_argument("--mu", type=float, default=TAUBIN_MU)
    parser.add_argument("--boundary", choices=["smooth", "fixed"], default="smooth")
    parser.add_argument("--keep", type=float, default=0.1, help="reduce: fraction kept")
    parser.add_argument("--weights", help="reduce: d=1,p=1,c=1,u=1,colour=1")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)

    def log(text):
        if not args.quiet:
            print(text, file=sys.stderr)

    # A batch system's SIGTERM (or a closed terminal's SIGHUP) stops the run as Ctrl-C does:
    # the finally blocks remove the temporary output and the work folder. The caller's handlers
    # come back at the end (main may be called from a program, in its main thread only).
    handlers = {}
    if threading.current_thread() is threading.main_thread():
        handlers = {signum: signal.signal(signum, _raise_terminated)
                    for signum in (signal.SIGTERM, signal.SIGHUP)}
    try:
        return _main(args, log)
    finally:
        for signum, handler in handlers.items():
            signal.signal(signum, handler)


def _main(args, log):
    try:
        import pointfan

        try:
            index = run(args.op, args.input, args.out, scheduler=args.scheduler,
                        workers=args.workers, memory_limit=args.memory_limit,
                        tile_points=args.tile_points, chunk_points=args.chunk_points,
                        work_dir=args.work_dir, keep_work=args.keep_work, k=args.k,
                        candidates=args.candidates, max_angle_deg=args.max_angle_deg,
                        operator=args.operator, iterations=args.iterations,
                        lambda_=args.lambda_, mu=args.mu, boundary=args.boundary,
                        keep=args.keep, weights=args.weights, index_path=args.index,
                        seed=args.seed, show_progress=(not args.quiet) and sys.stderr.isatty(),
                        log=log)
        except pointfan.Cancelled:
            raise KeyboardInterrupt from None
    except (TilingError, ValueError) as error:
        print(f"pointfan: error: {error}", file=sys.stderr)
        return 2
    except ClusterError as error:
        print(f"pointfan: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("pointfan: interrupted", file=sys.stderr)
        return 130
    except _Terminated as stop:
        print(f"pointfan: {signal.Signals(stop.signum).name}: stopped", file=sys.stderr)
        return 128 + stop.signum
    log(f"{args.op}: {index['points']} points in {len(index['tiles'])} tiles "
        f"(halo {index['halo']:.4g}) -> {args.out}, {index['seconds']['total']:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
