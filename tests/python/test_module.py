"""The Python module: NumPy views, construction, pickling, files, algorithms, errors.

Run with Debian's interpreter, which sees Debian's numpy and Dask (a bare `python3` or
`pytest` may be another one first on PATH; conftest.py then stops with that message):
``PF_PYTHON_PATH=build/release/python /usr/bin/python3 -m pytest -q tests/python``.
"""

import gc
import json
import os
import pickle
import subprocess

import numpy as np
import pytest

import pointfan

#: Rounding of plane fits and float32 normals on exact grids (float32 has 24 bits).
NORMAL_TOLERANCE = 1e-5
#: A planar configuration is a fixed point of every smoothing operator up to double rounding
#: of coordinates of order 1.
PLANAR_TOLERANCE = 1e-12


def plane_grid(n=20, spacing=0.1, z=0.0):
    x, y = np.meshgrid(np.arange(n) * spacing, np.arange(n) * spacing)
    return np.column_stack([x.ravel(), y.ravel(), np.full(n * n, z)])


def fibonacci_sphere(n=2000, radius=1.0):
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = np.pi * (1 + 5 ** 0.5) * i
    return radius * np.column_stack(
        [np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])


# --- NumPy views -----------------------------------------------------------------------------


def test_positions_are_a_view_sharing_memory_with_the_cloud():
    cloud = pointfan.Cloud(plane_grid(5))
    view = cloud.positions
    assert view.dtype == np.float64 and view.shape == (25, 3)
    assert np.shares_memory(view, cloud.positions)
    assert isinstance(view.base, pointfan.Cloud)
    view[3, 2] = 7.5
    assert cloud.positions[3, 2] == 7.5


def test_a_view_keeps_its_cloud_alive():
    cloud = pointfan.Cloud(plane_grid(5))
    view = cloud.positions
    expected = view.copy()
    del cloud
    gc.collect()
    np.testing.assert_array_equal(view, expected)


def test_normals_and_colours_are_float32_views_and_absent_as_none():
    points = plane_grid(4)
    cloud = pointfan.Cloud(points)
    assert cloud.normals is None and cloud.colors is None and not cloud.has_normals
    normals = np.tile([0.0, 0.0, 1.0], (16, 1))
    cloud.normals = normals
    assert cloud.normals.dtype == np.float32 and cloud.has_normals
    view = cloud.normals
    cloud.normals = -normals  # copied in place: the earlier view sees it
    assert np.shares_memory(view, cloud.normals)
    assert view[0, 2] == -1.0


def test_mesh_vertices_share_memory_with_the_mesh():
    mesh = pointfan.Mesh(plane_grid(3), np.array([[0, 1, 4], [0, 4, 3]]))
    positions = mesh.vertices.positions
    positions[0, 0] = -1.0
    assert mesh.vertices.positions[0, 0] == -1.0
    assert mesh.faces.dtype == np.uint32 and mesh.faces.shape == (2, 3)
    del mesh
    gc.collect()
    assert positions[0, 0] == -1.0


def test_construction_refuses_wrong_shapes_and_sizes():
    with pytest.raises(pointfan.InputError, match=r"shape \(n, 3\)"):
        pointfan.Cloud(np.zeros((4, 2)))
    cloud = pointfan.Cloud(np.zeros((4, 3)))
    with pytest.raises(pointfan.InputError, match="4 points"):
        cloud.normals = np.zeros((3, 3))
    with pytest.raises(ValueError, match="vertex index 9"):
        pointfan.Mesh(np.zeros((4, 3)), np.array([[0, 1, 9]]))
    assert issubclass(pointfan.InputError, ValueError)


def test_an_empty_cloud_has_empty_views():
    cloud = pointfan.Cloud(np.empty((0, 3)))
    assert len(cloud) == 0 and cloud.positions.shape == (0, 3)
    lo, hi = cloud.bbox
    assert (lo > hi).all()


# --- pickling --------------------------------------------------------------------------------


def test_cloud_pickles_with_every_attribute():
    rng = np.random.default_rng(5)
    points = rng.normal(size=(100, 3))
    normals = points / np.linalg.norm(points, axis=1)[:, None]
    cloud = pointfan.Cloud(points, normals=normals, colors=rng.random((100, 3)))
    cloud.set_scalar("confidence", rng.random(100), "double")
    cloud.scanners = np.array([[0.0, 0.0, 5.0]])
    copy = pickle.loads(pickle.dumps(cloud))
    np.testing.assert_array_equal(copy.positions, cloud.positions)
    np.testing.assert_array_equal(copy.normals, cloud.normals)
    np.testing.assert_array_equal(copy.colors, cloud.colors)
    np.testing.assert_array_equal(copy.scalars["confidence"], cloud.scalars["confidence"])
    np.testing.assert_array_equal(copy.scanners, cloud.scanners)
    assert not np.shares_memory(copy.positions, cloud.positions)


def test_mesh_pickles():
    mesh = pointfan.Mesh(plane_grid(3), np.array([[0, 1, 4], [0, 4, 3]]))
    copy = pickle.loads(pickle.dumps(mesh))
    np.testing.assert_array_equal(copy.faces, mesh.faces)
    np.testing.assert_array_equal(copy.vertices.positions, mesh.vertices.positions)


# --- files -----------------------------------------------------------------------------------


@pytest.mark.parametrize("ascii_ply", [False, True])
def test_ply_round_trip_keeps_positions_and_normals(tmp_path, ascii_ply):
    points = fibonacci_sphere(300)
    cloud = pointfan.Cloud(points, normals=points)
    path = str(tmp_path / "sphere.ply")
    pointfan.write(path, cloud, ascii=ascii_ply)
    back = pointfan.read(path)
    np.testing.assert_array_equal(back.positions, cloud.positions)
    np.testing.assert_array_equal(back.normals, cloud.normals)


def test_reading_a_missing_file_names_it(tmp_path):
    missing = str(tmp_path / "nothing.ply")
    with pytest.raises(pointfan.InputError, match="nothing.ply"):
        pointfan.read(missing)


def test_non_finite_coordinates_are_refused_or_dropped(tmp_path):
    path = tmp_path / "nan.xyz"
    path.write_text("0 0 0\n1 0 0\nnan 0 0\n0 1 0\n")
    with pytest.raises(pointfan.InputError, match="vertex 2"):
        pointfan.read(str(path))
    mesh, info = pointfan.read_file(str(path), drop_invalid=True)
    assert len(mesh.vertices) == 3 and info["dropped"] == 1


# --- algorithms ------------------------------------------------------------------------------


def test_plane_normals_are_plus_z_after_mst_orientation():
    result = pointfan.normals(pointfan.Cloud(plane_grid(20)), k=8)
    assert result.normals.shape == (400, 3)
    np.testing.assert_allclose(result.normals[:, 2], 1.0, atol=NORMAL_TOLERANCE)
    assert result.components == 1


def test_sphere_normals_point_outwards():
    points = fibonacci_sphere(2000)
    result = pointfan.normals(pointfan.Cloud(points))
    radial = np.einsum("ij,ij->i", result.normals, points)
    assert (radial > 0.99).all()


def test_fans_of_a_sphere_agree_with_the_outward_normals():
    points = fibonacci_sphere(2000)
    result = pointfan.fans(pointfan.Cloud(points))
    faces = result.mesh.faces.astype(np.int64)
    assert result.triangles == len(faces) and result.triangles_before_dedup >= len(faces)
    a, b, c = (points[faces[:, i]] for i in range(3))
    face_normals = np.cross(b - a, c - a)
    centre = (a + b + c) / 3
    assert (np.einsum("ij,ij->i", face_normals, centre) > 0).all()
    # Each distinct triangle once.
    assert len(np.unique(np.sort(faces, axis=1), axis=0)) == len(faces)


@pytest.mark.parametrize("operator", ["linsen", "taubin", "laplace", "geometric"])
def test_smoothing_leaves_the_inside_of_a_plane_in_the_plane(operator):
    cloud = pointfan.Cloud(plane_grid(15, z=0.25))
    result = pointfan.smooth(cloud, operator=operator, iterations=3, boundary="fixed")
    np.testing.assert_allclose(result.cloud.positions[:, 2], 0.25, atol=PLANAR_TOLERANCE)
    assert result.iterations == 3


def test_smoothing_is_the_same_for_any_thread_count():
    rng = np.random.default_rng(3)
    points = fibonacci_sphere(1500) + rng.normal(scale=0.01, size=(1500, 3))
    one = pointfan.smooth(pointfan.Cloud(points), iterations=2, threads=1).cloud.positions
    two = pointfan.smooth(pointfan.Cloud(points), iterations=2, threads=2).cloud.positions
    np.testing.assert_array_equal(one, two)


def test_reduction_keeps_the_asked_fraction_and_a_hierarchy_that_reinserts_all():
    points = fibonacci_sphere(1000)
    cloud = pointfan.Cloud(points)
    result = pointfan.reduce(cloud, keep=0.25)
    assert result.points_in == 1000 and result.points_out == 250
    assert len(result.kept_ids) == 250 and len(result.deletion_order) == 750
    np.testing.assert_array_equal(result.cloud.positions, points[result.kept_ids])
    level, ids = result.hierarchy.reinsert(1000)
    np.testing.assert_allclose(level.positions, points[ids], atol=1e-9)


def test_reduction_on_two_threads_batches_deletions_and_keeps_the_one_thread_order():
    """The batched deletion loop (two threads, nearest rings) commits in the queue's order:
    the same deletions, kept points and details as one thread, most of them from batches."""
    rng = np.random.default_rng(11)
    points = fibonacci_sphere(6000) + rng.normal(scale=0.002, size=(6000, 3))
    cloud = pointfan.Cloud(points)
    one = pointfan.reduce(cloud, keep=0.1, threads=1)
    two = pointfan.reduce(cloud, keep=0.1, threads=2)
    np.testing.assert_array_equal(one.deletion_order, two.deletion_order)
    np.testing.assert_array_equal(one.kept_ids, two.kept_ids)
    np.testing.assert_array_equal(one.cloud.positions, two.cloud.positions)
    level_one, ids_one = one.hierarchy.reinsert(6000)
    level_two, ids_two = two.hierarchy.reinsert(6000)
    np.testing.assert_array_equal(ids_one, ids_two)
    np.testing.assert_array_equal(level_one.positions, level_two.positions)
    assert one.batched_deletions == 0
    # Batches need a second thread to hand members to: on a one-core machine the loop keeps
    # to one at a time (the result is the same either way, asserted above).
    if len(os.sched_getaffinity(0)) >= 2:
        assert two.batched_deletions > len(two.deletion_order) // 2


def test_reduction_rings_are_named_and_both_kinds_reinsert_every_point():
    points = fibonacci_sphere(1000)
    cloud = pointfan.Cloud(points)
    for rings in ("nearest", "angle"):
        result = pointfan.reduce(cloud, keep=0.25, rings=rings)
        assert result.rings == rings
        assert result.points_out == 250
        level, ids = result.hierarchy.reinsert(1000)
        np.testing.assert_allclose(level.positions, points[ids], atol=1e-9)
    with pytest.raises(pointfan.InputError) as error:
        pointfan.reduce(cloud, keep=0.25, rings="knn")
    assert str(error.value) == "rings = knn: must be angle or nearest"


def test_refinement_rings_are_named_and_both_kinds_insert_on_the_sphere():
    points = fibonacci_sphere(400)
    cloud = pointfan.Cloud(points)
    for rings in ("nearest", "angle"):
        result = pointfan.refine(cloud, factor=2.0, rings=rings)
        assert result.rings == rings
        assert result.points_in == 400 and result.points_out == 800 and result.inserted == 400
        np.testing.assert_array_equal(result.cloud.positions[:400], points)
        # Spacing h ~ sqrt(4 pi / 400) = 0.18: a point in a chord triangle lies at most
        # h^2 / 2 = 0.016 below the unit sphere, and the normal move only brings it closer.
        radii = np.linalg.norm(result.cloud.positions[400:], axis=1)
        assert np.abs(radii - 1.0).max() < 0.016
    # The wrapper's default is the core's (RefinementOptions::rings).
    assert pointfan.refine(cloud, factor=1.2).rings == \
        pointfan._pointfan.refine(cloud, factor=1.2)["rings"]
    with pytest.raises(pointfan.InputError) as error:
        pointfan.refine(cloud, rings="knn")
    assert str(error.value) == "rings = knn: must be angle or nearest"


def test_sampling_is_repeatable_and_on_the_mesh():
    mesh = pointfan.Mesh(plane_grid(2, spacing=1.0), np.array([[0, 1, 3], [0, 3, 2]]))
    a = pointfan.sample(mesh, 500, seed=7)
    b = pointfan.sample(mesh, 500, seed=7)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert (a.positions[:, 2] == 0).all()
    assert ((a.positions[:, :2] >= 0) & (a.positions[:, :2] <= 1)).all()


def test_knn_finds_grid_neighbours_at_the_spacing():
    spacing = 0.1
    indices, squared = pointfan.knn(plane_grid(10, spacing), 4)
    assert indices.shape == (100, 4)
    np.testing.assert_allclose(np.sqrt(squared[55]), spacing, rtol=1e-12)


def test_nearest_distances_with_fewer_points_than_k_are_infinite():
    d = pointfan.nearest_distances(np.zeros((2, 3)), np.array([[0.0, 0.0, 1.0]]), 3)
    np.testing.assert_array_equal(d[0, :2], [1.0, 1.0])
    assert np.isinf(d[0, 2])


# --- errors ----------------------------------------------------------------------------------


def test_bad_options_raise_input_error_with_the_cli_message():
    cloud = pointfan.Cloud(plane_grid(5))
    with pytest.raises(pointfan.InputError, match="orientation"):
        pointfan.normals(cloud, orientation="sideways")
    with pytest.raises(pointfan.InputError):
        pointfan.normals(cloud, k=2)
    with pytest.raises(pointfan.InputError):
        pointfan.smooth(pointfan.Cloud(np.empty((0, 3))))
    with pytest.raises(pointfan.InputError, match="weights"):
        pointfan.reduce(cloud, weights="q=1")


#: Values the core refuses (pointcloud::validate) and its words, the same in the CLI and here.
REFUSED_NEIGHBOURHOODS = [
    (dict(k=300), "--k 300", "k = 300: must be 3 to 255"),
    (dict(k=2), "--k 2", "k = 2: must be 3 to 255"),
    (dict(candidates=8), "--candidates 8",
     "candidates = 8: must exceed k = 8 and be at most 1024 (or 0 for 3k)"),
    (dict(max_angle_deg=180.0), "--max-angle-deg 180",
     "max angle = 180 degrees: must lie strictly between 0 and 180"),
    (dict(max_angle_deg=float("nan")), "--max-angle-deg nan",
     "max angle = nan degrees: must lie strictly between 0 and 180"),
]
REFUSED_SMOOTHING = [
    (dict(iterations=-1), "--iterations -1", "iterations = -1: must be >= 0"),
    (dict(lambda_=0.0), "--lambda 0", "lambda = 0: must be a finite number > 0"),
    (dict(mu=float("inf")), "--mu inf", "mu = inf: must be finite"),
    (dict(rebuild_every=-3), "--rebuild-every -3",
     "rebuild every = -3: must be >= 0 (0 = once at the start)"),
]


@pytest.mark.parametrize("function", ["normals", "fans", "smooth"])
@pytest.mark.parametrize("keywords,cli_options,message", REFUSED_NEIGHBOURHOODS)
def test_neighbourhood_options_are_refused_with_the_cores_words(function, keywords, cli_options,
                                                                message):
    cloud = pointfan.Cloud(plane_grid(5))
    with pytest.raises(ValueError) as error:
        getattr(pointfan, function)(cloud, **keywords)
    assert str(error.value) == message
    assert isinstance(error.value, pointfan.InputError)


@pytest.mark.parametrize("keywords,cli_options,message", REFUSED_SMOOTHING)
def test_smoothing_options_are_refused_with_the_cores_words(keywords, cli_options, message):
    with pytest.raises(pointfan.InputError) as error:
        pointfan.smooth(pointfan.Cloud(plane_grid(5)), **keywords)
    assert str(error.value) == message


@pytest.mark.parametrize("keywords,message", [
    (dict(k=300), "k = 300: must be 1 to 255"),
    (dict(keep=1.5), "keep = 1.5: must be in (0, 1]"),
    (dict(max_angle_deg=200.0), "max angle = 200 degrees: must lie strictly between 0 and 180"),
])
def test_reduction_options_are_refused_with_the_cores_words(keywords, message):
    with pytest.raises(pointfan.InputError) as error:
        pointfan.reduce(pointfan.Cloud(plane_grid(5)), **keywords)
    assert str(error.value) == message


def test_the_tile_entry_points_refuse_what_the_core_refuses():
    core = pointfan._pointfan
    points = plane_grid(5)
    own = np.ones(len(points), dtype=bool)
    box = dict(ext_lo=[-np.inf] * 3, ext_hi=[np.inf] * 3, own_lo=[-np.inf] * 3,
               own_hi=[np.inf] * 3)
    for function in (core.tile_normals, core.tile_fans, core.tile_smooth):
        with pytest.raises(pointfan.InputError) as error:
            function(points, own, k=300, **box)
        assert str(error.value) == "k = 300: must be 3 to 255"
    with pytest.raises(pointfan.InputError) as error:
        core.tile_smooth(points, own, lambda_=-1.0, **box)
    assert str(error.value) == "lambda = -1: must be a finite number > 0"
    with pytest.raises(pointfan.InputError) as error:
        core.tile_reduce(points, own, k=300, **box)
    assert str(error.value) == "k = 300: must be 1 to 255"
    with pytest.raises(pointfan.InputError) as error:
        core.tile_reduce(points, own, keep=0.0, **box)
    assert str(error.value) == "keep = 0: must be in (0, 1]"


@pytest.mark.parametrize("keywords,cli_options,message",
                         REFUSED_NEIGHBOURHOODS[:1] + REFUSED_SMOOTHING[:2])
def test_the_cli_refuses_the_same_values_with_the_same_words(pointfan_binary, tmp_path, keywords,
                                                             cli_options, message):
    if not _has_command(pointfan_binary, "smooth"):
        pytest.skip("the pointfan program with its smooth command is not built")
    path = str(tmp_path / "in.ply")
    pointfan.write(path, pointfan.Cloud(plane_grid(5)))
    with pytest.raises(ValueError) as error:
        pointfan.smooth(pointfan.read(path), **keywords)
    run = subprocess.run([pointfan_binary, "smooth", path, "--out", str(tmp_path / "out.ply")]
                         + cli_options.split(), capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr == f"pointfan: error: {error.value}\n"
    assert str(error.value) == message


def test_the_cli_refuses_a_reduction_k_with_the_same_words(pointfan_binary, tmp_path):
    if not _has_command(pointfan_binary, "reduce"):
        pytest.skip("the pointfan program with its reduce command is not built")
    path = str(tmp_path / "in.ply")
    pointfan.write(path, pointfan.Cloud(plane_grid(5)))
    with pytest.raises(ValueError) as error:
        pointfan.reduce(pointfan.read(path), k=300)
    run = subprocess.run([pointfan_binary, "reduce", path, "--out", str(tmp_path / "out.ply"),
                          "--keep", "0.5", "--k", "300"], capture_output=True, text=True)
    assert run.returncode == 2
    assert str(error.value) == "k = 300: must be 1 to 255"
    assert run.stderr == f"pointfan: error: {error.value}\n"


@pytest.mark.parametrize("arguments,message", [
    (["fans", "--k", "300"], "k = 300: must be 3 to 255"),
    (["smooth", "--lambda", "0"], "lambda = 0: must be a finite number > 0"),
    (["reduce", "--keep", "1.5"], "keep = 1.5: must be in (0, 1]"),
])
def test_the_tiled_driver_refuses_with_the_same_words_before_starting_a_cluster(
        tmp_path, capsys, arguments, message):
    import pointfan.distributed

    path = str(tmp_path / "in.ply")
    pointfan.write(path, pointfan.Cloud(plane_grid(5)))
    # No scheduler and no cluster: a refusal before the work starts returns at once.
    code = pointfan.distributed.main([arguments[0], path, "--out", str(tmp_path / "out.ply"),
                                      "--quiet"] + arguments[1:])
    assert code == 2
    assert capsys.readouterr().err == f"pointfan: error: {message}\n"
    assert sorted(os.listdir(tmp_path)) == ["in.ply"], "no work folder, no output"


def test_defaults_come_from_the_core():
    import inspect

    import pointfan.distributed

    core = pointfan._pointfan
    # Taubin's (1995) pair satisfies his condition mu < -lambda < 0.
    assert core.TAUBIN_MU < -core.TAUBIN_LAMBDA < 0
    assert core.MIN_K <= core.DEFAULT_K <= core.MAX_K < core.MAX_CANDIDATES
    expected = dict(lambda_=core.TAUBIN_LAMBDA, mu=core.TAUBIN_MU, k=core.DEFAULT_K,
                    max_angle_deg=core.DEFAULT_MAX_ANGLE_DEG, iterations=core.DEFAULT_ITERATIONS)
    for function in (pointfan.smooth, pointfan.distributed.run):
        parameters = inspect.signature(function).parameters
        for name, value in expected.items():
            assert parameters[name].default == value, (function.__name__, name)
    for function in (pointfan.normals, pointfan.fans):
        parameters = inspect.signature(function).parameters
        assert parameters["k"].default == core.DEFAULT_K
        assert parameters["max_angle_deg"].default == core.DEFAULT_MAX_ANGLE_DEG
    # The module's own keyword defaults, as its docstrings show them.
    assert f"lambda_: float = {core.TAUBIN_LAMBDA}" in core.smooth.__doc__
    assert f"mu: float = {core.TAUBIN_MU}" in core.smooth.__doc__


def test_the_cli_defaults_are_the_cores(pointfan_binary):
    if not _has_command(pointfan_binary, "smooth"):
        pytest.skip("the pointfan program with its smooth command is not built")
    text = subprocess.run([pointfan_binary, "smooth", "--help"], capture_output=True,
                          text=True).stdout
    core = pointfan._pointfan
    for option, value in [("--lambda", core.TAUBIN_LAMBDA), ("--mu", core.TAUBIN_MU),
                          ("--k", core.DEFAULT_K), ("--iterations", core.DEFAULT_ITERATIONS)]:
        line = next(line for line in text.splitlines() if line.strip().startswith(option + " "))
        assert line.split()[1].endswith(f"={value:g}"), line


def test_a_progress_callback_returning_false_cancels_as_a_keyboard_interrupt():
    cloud = pointfan.Cloud(fibonacci_sphere(3000))
    stages = []

    def stop(stage, fraction):
        stages.append(stage)
        return False

    with pytest.raises(pointfan.Cancelled):
        pointfan.smooth(cloud, progress=stop)
    assert issubclass(pointfan.Cancelled, KeyboardInterrupt) and stages


# --- the CLI, where built --------------------------------------------------------------------


def _has_command(binary, command):
    if binary is None:
        return False
    return subprocess.run([binary, command, "--help"], capture_output=True).returncode == 0


def test_fans_equal_the_cli_on_the_same_input(pointfan_binary, tmp_path):
    if not _has_command(pointfan_binary, "fans"):
        pytest.skip("the pointfan program with its fans command is not built")
    points = fibonacci_sphere(3000)
    path, out, report = (str(tmp_path / n) for n in ("in.ply", "out.ply", "out.json"))
    pointfan.write(path, pointfan.Cloud(points))
    subprocess.run([pointfan_binary, "fans", path, "--out", out, "--json", report], check=True,
                   capture_output=True)
    cli = pointfan.read_mesh(out)
    module = pointfan.fans(pointfan.read(path)).mesh
    np.testing.assert_array_equal(cli.faces, module.faces)
    np.testing.assert_array_equal(cli.vertices.normals, module.vertices.normals)
    with open(report) as f:
        assert json.load(f)["triangles"] == len(module.faces)


def test_smooth_equals_the_cli_on_the_same_input(pointfan_binary, tmp_path):
    if not _has_command(pointfan_binary, "smooth"):
        pytest.skip("the pointfan program with its smooth command is not built")
    rng = np.random.default_rng(11)
    points = fibonacci_sphere(3000) + rng.normal(scale=0.005, size=(3000, 3))
    path, out = str(tmp_path / "in.ply"), str(tmp_path / "out.ply")
    pointfan.write(path, pointfan.Cloud(points))
    subprocess.run([pointfan_binary, "smooth", path, "--out", out], check=True,
                   capture_output=True)
    cli = pointfan.read(out)
    module = pointfan.smooth(pointfan.read(path)).cloud
    np.testing.assert_array_equal(cli.positions, module.positions)


def test_module_docstring_example_names_exist():
    for name in ("read_mesh", "sample", "fans", "smooth", "reduce", "write", "distance_to_fans"):
        assert hasattr(pointfan, name)
    assert "ten lines" in pointfan.__doc__
    assert os.path.basename(pointfan.__file__) == "__init__.py"


@pytest.mark.parametrize("operator", ["linsen", "taubin", "laplace", "geometric"])
def test_a_smoothing_tile_moves_its_own_points_as_the_whole_cloud_does(operator):
    # tile_smooth makes rings only within 2 x iterations - 1 hops of its own points and moves
    # only those: the own rows must still be those of smoothing every point, bit for bit.
    u, v = np.meshgrid(np.linspace(0.0, 1.0, 45), np.linspace(0.0, 1.0, 45))
    rng = np.random.default_rng(3)
    points = np.column_stack([u.ravel(), v.ravel(),
                              0.1 * np.sin(6 * u.ravel()) * np.cos(4 * v.ravel())])
    points[:, :2] += rng.uniform(-0.004, 0.004, size=(len(points), 2))
    own = points[:, 0] < 0.3
    box = dict(ext_lo=[-np.inf] * 3, ext_hi=[np.inf] * 3, own_lo=[-np.inf] * 3,
               own_hi=[np.inf] * 3)
    tile = pointfan._pointfan.tile_smooth(points, own, operator=operator, iterations=3, **box)
    assert tile["halo_failures"] == 0
    whole = pointfan.smooth(pointfan.Cloud(points), operator=operator, iterations=3,
                            update_normals=False)
    assert np.array_equal(tile["positions"][own], whole.cloud.positions[own])
    # The points beyond the hops keep their input positions; all of them moved in `whole`.
    far = points[:, 0] > 0.9
    assert np.array_equal(tile["positions"][far], points[far])
    assert not np.array_equal(whole.cloud.positions[far], points[far])
