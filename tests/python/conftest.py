"""Finds the built `pointfan` package and shares the expensive fixtures of the suite.

The package is looked up in $PF_PYTHON_PATH (a folder holding pointfan/), else in the build
folders of this checkout (build/py/python, build/*/python, build-*/python). The folder is put
on sys.path and on PYTHONPATH, so that Dask worker processes started by the tests import the
same build. Run the suite with Debian's interpreter, which sees Debian's numpy and Dask:
``PF_PYTHON_PATH=build/release/python /usr/bin/python3 -m pytest -q tests/python``.
"""

import glob
import os
import sys

import numpy as np
import pytest

# An interpreter other than Debian's (e.g. a pyenv python3 first on PATH) lacks Debian's numpy
# and Dask: say so once instead of failing every test module on its imports.
try:
    import dask.distributed  # noqa: F401
    import numpy  # noqa: F401
except ImportError as error:
    pytest.exit(
        f"{sys.executable} cannot import {error.name}: run the suite with Debian's interpreter, "
        "PF_PYTHON_PATH=build/release/python /usr/bin/python3 -m pytest -q tests/python",
        returncode=2,
    )

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def _package_folder():
    env = os.environ.get("PF_PYTHON_PATH")
    if env:
        return env
    candidates = [os.path.join(ROOT, "build", "py", "python")]
    candidates += sorted(glob.glob(os.path.join(ROOT, "build", "*", "python")))
    candidates += sorted(glob.glob(os.path.join(ROOT, "build-*", "python")))
    candidates.append(os.path.join(ROOT, "build", "python"))
    for folder in candidates:
        if glob.glob(os.path.join(folder, "pointfan", "_pointfan*.so")):
            return folder
    return None


_FOLDER = _package_folder()
if _FOLDER is None:
    raise RuntimeError("the pointfan Python module is not built: build the target _pointfan "
                       "(configure with -DPF_WITH_PYTHON=ON) or set PF_PYTHON_PATH to the folder "
                       "holding pointfan/")
sys.path.insert(0, _FOLDER)
os.environ["PYTHONPATH"] = os.pathsep.join(
    [_FOLDER] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])

#: The CGAL demo bunny the distributed tests sample (skipped with a message when absent).
BUNNY = os.path.join(os.environ.get("PF_DATA_DIR", os.path.join(ROOT, "data")), "meshes",
                     "bunny00.off")
#: Points of the bunny sampling and tiles of the distributed runs (the issue's figures).
BUNNY_POINTS = 200_000
BUNNY_TILES = 8
#: Fixed seed of the sampling: every run sees the same cloud.
BUNNY_SEED = 1


def sorted_rows(faces):
    """The triangles as rows of sorted vertex indices, the rows in lexicographic order."""
    rows = np.sort(np.asarray(faces, dtype=np.int64), axis=1)
    return rows[np.lexsort(rows.T[::-1])]


def common_rows(a, b):
    """Rows (sorted triples) present in both sorted arrays of unique rows of bunny indices."""
    key = lambda r: (r[:, 0] * BUNNY_POINTS + r[:, 1]) * BUNNY_POINTS + r[:, 2]
    return len(np.intersect1d(key(a), key(b), assume_unique=True))


@pytest.fixture(scope="session")
def package_folder():
    return _FOLDER


@pytest.fixture(scope="session")
def pointfan_binary():
    """The built `pointfan` program, or None."""
    # The program of the same build as the module first: results are compared exactly.
    same_build = os.path.join(os.path.dirname(_FOLDER), "apps", "pointfan", "pointfan")
    for path in [same_build, os.path.join(ROOT, "build", "py", "apps", "pointfan", "pointfan")] + sorted(
            glob.glob(os.path.join(ROOT, "build", "*", "apps", "pointfan", "pointfan"))):
        if os.access(path, os.X_OK):
            return path
    return None


@pytest.fixture(scope="session")
def bunny_cloud():
    import pointfan

    if not os.path.isfile(BUNNY):
        pytest.skip(f"bunny mesh not found at {BUNNY} (run scripts/setup or set PF_DATA_DIR)")
    return pointfan.sample(pointfan.read_mesh(BUNNY), BUNNY_POINTS, seed=BUNNY_SEED)


@pytest.fixture(scope="session")
def bunny_ply(bunny_cloud, tmp_path_factory):
    import pointfan

    path = tmp_path_factory.mktemp("bunny") / "bunny200k.ply"
    pointfan.write(str(path), bunny_cloud)
    return str(path)


@pytest.fixture(scope="session")
def dask_client():
    """A LocalCluster of 2 worker processes with one thread each, shared by the suite."""
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                           memory_limit="3GiB", dashboard_address=None)
    client = Client(cluster)
    yield client
    client.close()
    cluster.close()
