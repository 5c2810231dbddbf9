"""Tiling of large point clouds for :mod:`pointfan.distributed`.

* Binary PLY files are read in byte ranges: the header (parsed by the C++ core,
  pointcloud/ply_header.h, the parser ``pointfan.read`` uses) gives a fixed record size, so chunk
  ``[start, start + count)`` of the vertices is at ``offset + start * record_size`` and every
  worker reads its own chunk; the client reads only the header and a few hundred records.
* Tiles are the leaves of a kd split by point count, made on a uniform sample of the points:
  each split halves the points of a box at the quantile of its longest axis. Leaves are
  half-open boxes ``lo <= x < hi`` whose outer faces are at infinity, so every point has
  exactly one owner tile.
* The halo of a tile is a margin ``h`` around its box; the tile holds its own points plus all
  points within the extended box. ``h`` is measured from the data (the distance to the k-th
  and k'-th nearest neighbours of a sample of the points, found exactly over all chunks) and
  checked per tile by the C++ entry points (see python/src/tiles.cpp).
"""

import contextlib
import functools
import math
import os
import re

import numpy as np

from . import _pointfan, machine

#: Quantile of the neighbour distances the halo is sized from: nearly every point's
#: neighbourhood fits; the rest is caught by the per-tile verification and a retry.
HALO_QUANTILE = 0.99
#: Safety factor on the measured radius: points near a sparse patch need more.
HALO_SAFETY = 1.5

#: NumPy type codes of the PLY types (the record dtype of a layout's raw records).
_NUMPY_CODES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}


@functools.lru_cache(maxsize=1)
def direct_writes():
    """Whether this machine's tasks write their large blocks past the page cache (O_DIRECT:
    the partition's files, read back the same way, and the write stage's vertex blocks):
    ``POINTFAN_DIRECT_WRITES=1`` or ``0`` says so, else yes exactly where the kernel
    reports its free pages to a host (a virtio-balloon device with feature bit 5, free page
    reporting, the rule of the programs' allocator, apps/pointfan/huge_pages.h). There every
    fresh page of the page cache is a fault in the host: writing 2.4 GB into the page cache
    after it was dropped took 15 s here, with O_DIRECT 0.8 s. Elsewhere the page cache is the
    faster way (the write returns before the disk has the data)."""
    setting = os.environ.get("POINTFAN_DIRECT_WRITES", "")
    if setting in ("0", "1"):
        return setting == "1"
    return machine.free_page_reporting()


class TilingError(ValueError):
    """Input the tiling cannot take (the driver prints it and exits with 2)."""


@contextlib.contextmanager
def _as_tiling_error():
    """The core's InputError (a bad or damaged file) as the TilingError the driver reports."""
    try:
        yield
    except _pointfan.InputError as error:
        raise TilingError(str(error)) from None


def ply_layout(path):
    """The vertex layout (a :class:`pointfan._pointfan.PlyLayout`: ``path``, ``count``,
    ``record_size``, ``offset``, ``fields``, ``faces``, ``has_normals``, ``has_colors``;
    picklable) of a binary PLY file whose vertex element has fixed-size properties only (x, y, z
    required), from the core's header parser (pointcloud/ply_header.h), or None when the file is
    not such a PLY file (not PLY, ascii, lists in the vertex element, vertices after a
    variable-size element). Raises TilingError for a file that does not exist or whose header is
    damaged, and for records that do not fit in the file."""
    with _as_tiling_error():
        return _pointfan.ply_layout(os.fspath(path))


def record_dtype(layout):
    """The NumPy dtype of one raw vertex record of ``layout`` (fields at their byte offsets, in
    the file's byte order)."""
    order = "<" if layout.format == "binary_little_endian" else ">"
    names, formats, offsets = [], [], []
    for name, ply_type, offset in layout.fields:
        names.append(name)
        formats.append(order + _NUMPY_CODES[ply_type])
        offsets.append(offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                     "itemsize": layout.record_size})


def chunk_ranges(count, chunk_points):
    """[(start, count)] covering ``count`` vertices in chunks of at most ``chunk_points``."""
    return [(s, min(chunk_points, count - s)) for s in range(0, count, chunk_points)]


def read_records(layout, start, count):
    """Records ``[start, start + count)`` of the vertex element as they are in the file (a
    structured array of :func:`record_dtype`), read from their byte range by the core."""
    with _as_tiling_error():
        return layout.read_records(start, count).view(record_dtype(layout))


def read_columns(layout, start, count):
    """(positions float64 (n, 3), normals float32 or None, colours float32 in [0, 1] or None) of
    vertices ``[start, start + count)``, read from their byte range and decoded by the core as
    ``pointfan.read`` decodes them (integer colours divided by their type's largest value)."""
    with _as_tiling_error():
        return layout.read(start, count)


def partition_range(layout, start, count, tiles, ext_lo, ext_hi, path, direct=False):
    """Vertices ``[start, start + count)`` sorted into the tiles of ``tiles`` (a KdTiles) with
    halo copies for the extended boxes ``ext_lo``/``ext_hi``, written to ``path`` as the
    partition's records, tile after tile, by the core (``tile_partition_range``, which reads the
    range itself into memory it keeps from call to call; with ``direct`` past the page cache, see
    :func:`direct_writes`); returns counts (T, 2) and each tile's byte block (bytes, T + 1)."""
    with _as_tiling_error():
        return _pointfan.tile_partition_range(layout, start, count, tiles.nodes, ext_lo, ext_hi,
                                              os.fspath(path), direct=direct)


def read_positions_at(layout, indices):
    """Positions float64 (n, 3) of the vertices ``indices``, each record read by itself
    (pread) with the kernel's read-ahead turned off: a few hundred points spread over a large
    file cost a few hundred small reads, not a read-ahead window each (through a mapping of the
    whole file, 512 points of a 2.4 GB file took 1.6 s with a cold page cache, a tenth of that
    for a tenth of the file)."""
    dtype = record_dtype(layout)
    indices = np.asarray(indices, dtype=np.int64)
    if len(indices) and (indices.min() < 0 or indices.max() >= layout.count):
        raise TilingError(f"{layout.path}: vertex index out of range")
    raw = bytearray(len(indices) * layout.record_size)
    fd = os.open(layout.path, os.O_RDONLY)
    try:
        with contextlib.suppress(OSError, AttributeError):
            os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_RANDOM)
        for j, i in enumerate(indices.tolist()):
            record = os.pread(fd, layout.record_size, layout.offset + i * layout.record_size)
            if len(record) != layout.record_size:
                raise TilingError(f"{layout.path}: truncated at vertex {i}")
            raw[j * layout.record_size:(j + 1) * layout.record_size] = record
    finally:
        os.close(fd)
    records = np.frombuffer(bytes(raw), dtype=dtype)
    return np.stack([records[name].astype(np.float64) for name in ("x", "y", "z")], axis=1)


def write_records(layout, start, rows):
    """Writes ``rows`` (whole records of ``layout``, a contiguous structured array) over vertex
    records ``start, start + 1, ...`` of the existing file of ``layout``, in place."""
    with _as_tiling_error():
        layout.write_records(start, np.ascontiguousarray(rows))


def ply_header(vertices, properties, faces=None, comments=()):
    """The header (bytes) of a binary little-endian PLY file of ``vertices`` vertices with
    ``properties`` [(name, PLY type)] and, unless ``faces`` is None, that many
    ``list uchar int vertex_indices`` faces, written by the core (pointcloud/ply_header.h);
    ``comments`` are whole lines."""
    with _as_tiling_error():
        return _pointfan.ply_header(vertices, list(properties), faces=faces,
                                    comments=list(comments))


def check_finite(positions, start, path, indices=None):
    """Raises TilingError naming the first vertex whose coordinates are not finite: row i is
    vertex start + i, or indices[i] where the rows were read at ``indices``."""
    bad = ~np.isfinite(positions).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        vertex = start + i if indices is None else int(indices[i])
        raise TilingError(f"{path}: vertex {vertex}: coordinate is not finite "
                          f"({positions[i].tolist()})")


class KdTiles:
    """Leaves of a kd split: ``lo``/``hi`` (T, 3) own boxes, half-open, outer faces infinite;
    ``nodes`` the split tree (axis, value, left, right; leaves have axis -1 and left = tile)."""

    def __init__(self, lo, hi, nodes):
        self.lo = np.asarray(lo, dtype=np.float64)
        self.hi = np.asarray(hi, dtype=np.float64)
        self.nodes = np.asarray(nodes, dtype=np.float64).reshape(-1, 4)

    def __len__(self):
        return len(self.lo)

    def owner(self, positions):
        """Index of the tile owning each position (x < value goes left), int32."""
        return _pointfan.tile_owner(np.ascontiguousarray(positions, dtype=np.float64),
                                    self.nodes)


def kd_split(sample, tiles):
    """Splits space into ``tiles`` boxes holding about equal shares of ``sample`` (m, 3):
    recursive bisection at the quantile ``floor(t / 2) / t`` (np.quantile, linear) of the
    longest axis of the box's sample points, x < value going left; where that leaves one side
    empty, at the median; a box with fewer than two sample points, or all of them equal along
    the axis, keeps its remaining tiles merged. Needs at least one sample point. Computed by the
    core (``tile_split``), the split values as NumPy gives them."""
    sample = np.ascontiguousarray(sample, dtype=np.float64)
    if sample.ndim != 2 or sample.shape[1] != 3 or len(sample) == 0:
        raise TilingError("kd_split: the sample must be (m, 3) with m > 0")
    with _as_tiling_error():
        nodes, lo, hi = _pointfan.tile_split(sample, int(tiles))
    return KdTiles(lo, hi, nodes)


def extended_boxes(tiles, halo):
    """(lo, hi) of every tile's box grown by ``halo`` (a number or one per tile)."""
    halo = np.broadcast_to(np.asarray(halo, dtype=np.float64), (len(tiles),))[:, None]
    return tiles.lo - halo, tiles.hi + halo


def in_box(positions, lo, hi):
    """Mask of the positions inside the closed box [lo, hi]."""
    return np.all((positions >= lo) & (positions <= hi), axis=1)


def halo_members(positions, owner, tiles, halo):
    """For every tile, the indices of ``positions`` (with owner tile ``owner``) that lie in its
    extended box but are owned by another tile. Only points closer than the halo to a face of
    their own box can be in another tile's halo, so only those are tested against every box."""
    halo = np.broadcast_to(np.asarray(halo, dtype=np.float64), (len(tiles),))
    own_lo, own_hi = tiles.lo[owner], tiles.hi[owner]
    margin = np.minimum(positions - own_lo, own_hi - positions).min(axis=1)
    near = np.flatnonzero(margin <= halo.max())
    result = [np.empty(0, dtype=np.int64) for _ in range(len(tiles))]
    if len(near) == 0:
        return result
    p = positions[near]
    ext_lo, ext_hi = extended_boxes(tiles, halo)
    for t in range(len(tiles)):
        mask = in_box(p, ext_lo[t], ext_hi[t]) & (owner[near] != t)
        result[t] = near[mask]
    return result


def query_indices(count, queries):
    """Global indices of the sample points whose neighbour distances size the halo: evenly
    spread over the file (a file in scan order then still gives queries everywhere)."""
    queries = max(1, min(int(queries), int(count)))
    return np.unique(np.linspace(0, count - 1, queries).round().astype(np.int64))


def merge_neighbour_distances(parts, k):
    """Per query, the ``k + 1`` smallest of the distances found in every chunk ((q, k + 1)
    arrays), without the first (the query point itself, found at distance 0 in its chunk):
    (q, k) distances to the k nearest other points."""
    stacked = np.concatenate(parts, axis=1)
    if stacked.shape[1] > k + 1:
        # The k + 1 smallest first (linear in the chunks), then only those sorted.
        stacked = np.partition(stacked, k, axis=1)[:, :k + 1]
    stacked.sort(axis=1)
    return stacked[:, 1:k + 1]


def halo_width(op, r_k, r_candidates, steps=0):
    """The halo an operator needs, from the measured neighbour radii (model units):

    * normals: one candidate ball (k' nearest) around every own point;
    * fans: two, since a point whose candidates hold an own point can produce a triangle with
      an own corner;
    * smooth: one candidate ball plus ``steps`` ring hops (one Jacobi step reads the ring, so
      after S steps an own point depends on points S hops away), a hop being about r_k;
    * reduce: two candidate balls of context: the deletion order of a point depends on its
      neighbours' information content, which depends on theirs, so a wider margin keeps the
      tile border's own effect on the deletions away from the own points (measured on the
      bunny: one ball gave a distance to the original 4 % above the single-machine one).
    """
    if op == "normals":
        return HALO_SAFETY * r_candidates
    if op == "fans":
        return 2.0 * HALO_SAFETY * r_candidates
    if op == "smooth":
        return HALO_SAFETY * (r_candidates + steps * r_k)
    if op == "reduce":
        return 2.0 * HALO_SAFETY * r_candidates
    raise TilingError(f"operator '{op}' is not one of normals, fans, smooth, reduce")


def tile_count(points, tile_points):
    """Tiles for ``points`` points at about ``tile_points`` own points each."""
    return max(1, int(math.ceil(points / float(tile_points))))


_SIZE = re.compile(r"^\s*([0-9.]+)\s*([kmgt]?i?b?)?\s*$", re.IGNORECASE)


def parse_size(text):
    """Bytes of a size like '4GiB', '512MB', '1e9' (Dask's memory_limit syntax)."""
    m = _SIZE.match(str(text))
    if not m:
        raise TilingError(f"memory limit '{text}' is not a size like 4GiB")
    value = float(m.group(1))
    unit = (m.group(2) or "").lower().rstrip("b")
    factor = {"": 1, "k": 1e3, "m": 1e6, "g": 1e9, "t": 1e12,
              "ki": 1024, "mi": 1024 ** 2, "gi": 1024 ** 3, "ti": 1024 ** 4}[unit]
    return int(value * factor)
