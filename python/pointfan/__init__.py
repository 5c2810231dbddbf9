"""pointfan: L. Linsen, *Point Cloud Representation* (2001), from Python.

The C++ core (neighbourhoods with the angle criterion, MST-oriented normals, triangle fans,
the paper's smoothing operator, information-content reduction with its multiresolution
hierarchy) on NumPy arrays. Point attributes are NumPy views of the C++ storage (no copies);
options are keyword arguments with the C++ defaults; the GIL is released during the C++ work,
and Ctrl-C stops it (raising :class:`Cancelled`, a ``KeyboardInterrupt``). Bad input raises
:class:`InputError` (a ``ValueError``) with the same message as the command line.

What ``pointfan fans``, ``smooth`` and ``reduce`` do, in ten lines::

    import numpy as np
    import pointfan

    bunny = pointfan.read_mesh("data/meshes/bunny00.off")
    cloud = pointfan.sample(bunny, 200_000, seed=1)          # points on the surface
    mesh = pointfan.fans(cloud, k=8).mesh                    # pointfan fans --out fans.ply
    pointfan.write("fans.ply", mesh)
    smoothed = pointfan.smooth(cloud, iterations=10).cloud   # pointfan smooth
    reduced = pointfan.reduce(cloud, keep=0.1)               # pointfan reduce --keep 0.1
    pointfan.write("reduced.ply", reduced.cloud)
    print(pointfan.distance_to_fans(cloud, reduced.cloud).mean, np.asarray(mesh.faces).shape)

Large clouds are processed in tiles on a Dask cluster by ``/usr/bin/python3 -m pointfan.distributed``
(see :mod:`pointfan.distributed`).
"""

import types as _types

from . import _pointfan
from ._pointfan import (  # noqa: F401  (re-exported)
    Cancelled,
    Cloud,
    Hierarchy,
    InputError,
    Mesh,
    knn,
    nearest_distances,
    parse_weights,
    read,
    read_file,
    read_hierarchy,
    read_mesh,
    sample,
    write,
    write_hierarchy,
)

__all__ = [
    "Cancelled", "Cloud", "Hierarchy", "InputError", "Mesh", "Result",
    "DEFAULT_ITERATIONS", "DEFAULT_K", "DEFAULT_MAX_ANGLE_DEG", "MAX_CANDIDATES", "MAX_K",
    "MIN_K", "TAUBIN_LAMBDA", "TAUBIN_MU",
    "distance_to_fans", "fans", "knn", "nearest_distances", "normals", "parse_weights",
    "read", "read_file", "read_hierarchy", "read_mesh", "reduce", "refine", "sample", "smooth",
    "write", "write_hierarchy",
]

have_baselines = _pointfan.have_baselines

# The core's defaults and limits (pointcloud/smoothing.h, neighbourhood.h), read from the module
# so that the keywords below, the command line and pointfan.distributed cannot drift apart.
TAUBIN_LAMBDA = _pointfan.TAUBIN_LAMBDA  #: Taubin's lambda, the default smoothing factor
TAUBIN_MU = _pointfan.TAUBIN_MU  #: Taubin's mu, the default un-shrinking factor
DEFAULT_K = _pointfan.DEFAULT_K  #: neighbours per point
DEFAULT_MAX_ANGLE_DEG = _pointfan.DEFAULT_MAX_ANGLE_DEG  #: angle criterion, degrees
DEFAULT_ITERATIONS = _pointfan.DEFAULT_ITERATIONS  #: smoothing iterations
MIN_K, MAX_K = _pointfan.MIN_K, _pointfan.MAX_K  #: the range of k (inclusive)
MAX_CANDIDATES = _pointfan.MAX_CANDIDATES  #: most candidates k' searched per point


class Result(_types.SimpleNamespace):
    """The figures and outputs of one algorithm run, as attributes (and ``result["key"]``)."""

    def __getitem__(self, key):
        return getattr(self, key)

    def keys(self):
        return self.__dict__.keys()


def normals(cloud, *, k=DEFAULT_K, candidates=0, max_angle_deg=DEFAULT_MAX_ANGLE_DEG,
            orientation="mst", threads=0, progress=None):
    """Neighbourhoods (Section 3, angle criterion) and oriented normals.

    ``orientation``: ``"mst"`` (Hoppe et al. 1992: propagated along a minimal spanning tree,
    each component seeded at its highest point with the normal pointing +z), ``"scanner"``
    (towards the cloud's scanner positions) or ``"none"``. ``candidates`` 0 means 3k.
    Returns a :class:`Result` with ``normals`` ((n, 3) float32), ``boundary`` ((n,) uint8),
    ``ring_offsets``/``ring_indices`` (the rings, flat, counter-clockwise about the normals),
    ``components`` and ``seconds``.
    """
    return Result(**_pointfan.normals(cloud, k=k, candidates=candidates,
                                      max_angle_deg=max_angle_deg, orientation=orientation,
                                      threads=threads, progress=progress))


def fans(cloud, *, k=DEFAULT_K, candidates=0, max_angle_deg=DEFAULT_MAX_ANGLE_DEG,
         orientation="mst", triangles="select", threads=0, progress=None):
    """Triangle fans over the neighbourhoods, duplicates removed (Section 3; ``pointfan fans``).

    ``triangles`` chooses which fan triangles become faces, as ``pointfan fans --triangles``:
    ``"select"`` (no two overlapping at a shared corner, gaps closed: near a triangulation, the
    default), ``"cover"`` (those better ones do not cover) or ``"all"`` (the paper's fans).
    Returns a :class:`Result` with ``mesh`` (a :class:`Mesh` whose vertices are the points with
    their oriented normals), ``triangles``, ``triangles_before_dedup``,
    ``triangles_before_cover`` (the distinct fan triangles), ``triangle_set``,
    ``boundary_points``, ``components`` and ``seconds``.
    """
    return Result(**_pointfan.fans(cloud, k=k, candidates=candidates,
                                   max_angle_deg=max_angle_deg, orientation=orientation,
                                   triangles=triangles, threads=threads, progress=progress))


def smooth(cloud, *, operator="linsen", iterations=DEFAULT_ITERATIONS, lambda_=TAUBIN_LAMBDA,
           mu=TAUBIN_MU, k=DEFAULT_K, candidates=0, max_angle_deg=DEFAULT_MAX_ANGLE_DEG,
           rebuild_every=0, mask=None, boundary="smooth", update_normals=True, threads=0,
           progress=None):
    """Section 4 smoothing (``pointfan smooth``).

    ``operator``: ``"linsen"`` (the paper's geometric operator with Taubin's lambda|mu steps),
    ``"taubin"`` (uniform Laplacian, lambda|mu), ``"laplace"`` (uniform Laplacian, lambda
    only) or ``"geometric"`` (uniform Laplacian along the ring's normal, the paper's operator
    across it, lambda|mu). ``mask``: which points may move (None = all). ``boundary``: ``"smooth"`` or
    ``"fixed"``. Returns a :class:`Result` with ``cloud``, ``iterations``,
    ``mean_displacement``, ``max_displacement`` (model units), ``smoothed_points``,
    ``fallbacks`` and ``seconds``.
    """
    return Result(**_pointfan.smooth(cloud, operator=operator, iterations=iterations,
                                     lambda_=lambda_, mu=mu, k=k, candidates=candidates,
                                     max_angle_deg=max_angle_deg, rebuild_every=rebuild_every,
                                     mask=mask, boundary=boundary,
                                     update_normals=update_normals, threads=threads,
                                     progress=progress))


def reduce(cloud, *, keep=0.5, points=0, weights=None, k=8, max_angle_deg=90.0, mask=None,
           record_details=True, threads=0, progress=None, rings="nearest"):
    """Section 5.1-5.2 reduction (``pointfan reduce``).

    Keeps ``points`` points (or the fraction ``keep`` when ``points`` is 0), deleting the point
    of least information content first. ``weights``: ``"d=1,p=1,c=1,u=1,colour=1"`` or a dict.
    ``rings``: ``"angle"`` (Section 3) or ``"nearest"`` (the k nearest), as ``--rings``.
    Returns a :class:`Result` with ``cloud``, ``points_in``, ``points_out``, ``kept_ids``,
    ``deletion_order``, ``hierarchy`` (a :class:`Hierarchy`, when ``record_details``),
    ``batched_deletions`` (deletions computed ahead in batches on two threads and committed in
    the queue's order: the result is the one-thread one all the same) and ``seconds``.
    """
    return Result(**_pointfan.reduce(cloud, keep=keep, points=points, weights=weights, k=k,
                                     max_angle_deg=max_angle_deg, mask=mask,
                                     record_details=record_details, threads=threads,
                                     progress=progress, rings=rings))


def refine(cloud, *, factor=2.0, weights=None, k=8, max_angle_deg=90.0, rings="angle",
           progress=None):
    """Section 5.3 refinement without details (``pointfan refine IN --factor F``).

    Inserts points where the information content is highest until ``factor`` (1 to 10) times
    the points are present; the input points come first, unchanged. ``rings``: ``"angle"``
    (Section 3) or ``"nearest"`` (the k nearest), as ``--rings``. Returns a :class:`Result` with
    ``cloud``, ``points_in``, ``points_out``, ``inserted``, ``retired``, ``rings`` and
    ``seconds``.
    """
    return Result(**_pointfan.refine(cloud, factor=factor, weights=weights, k=k,
                                     max_angle_deg=max_angle_deg, rings=rings,
                                     progress=progress))


def distance_to_fans(points, cloud, *, k=8, search_points=8, threads=0):
    """Distance from ``points`` (a Cloud or an (n, 3) array) to the surface of the triangle
    fans of ``cloud`` (the reduction error of Figure 7): a :class:`Result` with ``mean``,
    ``p95`` and ``max``, in model units."""
    return Result(**_pointfan.distance_to_fans(points, cloud, k=k, search_points=search_points,
                                               threads=threads))
