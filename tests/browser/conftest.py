"""Fixtures of the browser tests, made with the real CLI on a CGAL demo mesh (bunny00.off, 37,706
vertices): the fans, one baseline, `pointfan evaluate` (for the distances), `pointfan render`
(the Embree still of view 0) and the viewer written by writeViewer (pf_write_viewer)."""

import json
import math
import os
import pathlib
import subprocess
import time

import pytest

from cdp import CHROMIUM, Browser

HERE = pathlib.Path(__file__).resolve().parent
SOURCE = HERE.parent.parent
BUILD = SOURCE / "build" / "release"
POINTFAN = pathlib.Path(os.environ.get("PF_POINTFAN", BUILD / "apps/pointfan/pointfan"))
WRITE_VIEWER = pathlib.Path(os.environ.get("PF_WRITE_VIEWER", BUILD / "tests/browser/pf_write_viewer"))
DATA = pathlib.Path(os.environ.get("PF_DEFAULT_DATA_DIR", SOURCE / "data"))
MESH = DATA / "meshes" / "bunny00.off"
# The Embree still the fans' canvas is compared with: `pointfan render`'s view 0 at this size.
EMBREE_SIZE = 512
# evaluate's pictures (the report's stills; its view 0 is the Embree image of the report's viewer).
EVALUATE_SIZE = 256
# Points sampled on the mesh for the fans and the baseline (half its vertices: quick to draw).
SAMPLES = 20000


def run(*args):
    start = time.monotonic()
    result = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300)
    if os.environ.get("PF_BROWSER_TIMES"):
        print(f"{time.monotonic() - start:6.2f} s  {args[1]}")
    assert result.returncode == 0, f"{args}: {result.stderr}"
    return result.stdout


def render_camera(box_min, box_max, size=EMBREE_SIZE):
    """View 0 of `pointfan render` (eval::orbitCameras with its defaults: vertical fov 40 deg,
    elevation 15 deg, margin 1.15, up +y; the ring starts at Eigen's unitOrthogonal(+y) = -x)."""
    centre = [(a + b) / 2 for a, b in zip(box_min, box_max)]
    radius = max(0.5 * math.dist(box_min, box_max), 1e-6)
    fov = 40.0
    distance = 1.15 * radius / math.sin(math.radians(fov) / 2)  # square image: x fov = y fov
    e = math.radians(15.0)
    direction = [-math.cos(e), math.sin(e), 0.0]
    eye = [c + distance * d for c, d in zip(centre, direction)]
    return {"eye": eye, "target": centre, "up": [0.0, 1.0, 0.0], "fov_deg": fov,
            "width": size, "height": size}


@pytest.fixture(scope="session")
def fixtures(tmp_path_factory):
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} not installed (scripts/setup installs Debian's chromium)")
    for need in (POINTFAN, WRITE_VIEWER, MESH):
        if not need.exists():
            pytest.skip(f"{need} missing (build pointfan and pf_write_viewer; scripts/setup unpacks the data)")
    d = tmp_path_factory.mktemp("viewer")
    # Points on the mesh (not its vertices), moved off it by two Laplacian steps (shrinking, as a
    # scan's noise would), so that the distances of the fans' and the baseline's vertices to the
    # reference are not all zero.
    run(POINTFAN, "sample", MESH, "--points", SAMPLES, "--out", d / "on-mesh.ply")
    run(POINTFAN, "smooth", d / "on-mesh.ply", "--operator", "laplace", "--iterations", "2", "--lambda", "0.5",
        "--out", d / "points.ply", "--quiet")
    # Each with its --json, so that `pointfan report d` finds the timings (NAME.json).
    run(POINTFAN, "fans", d / "points.ply", "--out", d / "fans.ply", "--quiet", "--json", d / "fans.json")
    run(POINTFAN, "reconstruct", d / "points.ply", "--method", "cgal-delaunay", "--out", d / "delaunay.ply",
        "--quiet", "--json", d / "cgal-delaunay.json")
    run(POINTFAN, "evaluate", "--reference", MESH, "--candidate", f"fans={d / 'fans.ply'}",
        "--candidate", f"cgal-delaunay={d / 'delaunay.ply'}", "--out", d / "eval", "--views", "2",
        "--size", EVALUATE_SIZE, "--samples", "20000", "--quiet", "--json", d / "eval.json")
    run(POINTFAN, "render", d / "fans.ply", "--views", "1", "--size", EMBREE_SIZE, "--out", d / "render", "--quiet")
    info = json.loads(run(POINTFAN, "info", d / "fans.ply", "--json", "-"))
    camera = render_camera(info["bbox_min"], info["bbox_max"])
    reference = json.loads(run(POINTFAN, "info", MESH, "--json", "-"))
    (d / "camera.json").write_text(json.dumps(camera))
    manifest = json.loads(run(
        WRITE_VIEWER, d / "out", d / "camera.json", f"reference={MESH}",
        f"fans={d / 'fans.ply'},{d / 'eval' / 'fans-distances.ply'}",
        f"cgal-delaunay={d / 'delaunay.ply'},{d / 'eval' / 'cgal-delaunay-distances.ply'}",
        f"points={d / 'points.ply'}"))
    return {"dir": d, "camera": camera, "reference_box": (reference["bbox_min"], reference["bbox_max"]), "manifest": manifest,
            "page": (d / "out" / "viewer" / "index.html").as_uri(),
            "embree_fans": d / "render" / "fans-v00-shaded.png"}


@pytest.fixture(scope="session")
def browser(fixtures):
    b = Browser()
    yield b
    b.close()


@pytest.fixture()
def page(browser):
    p = browser.new_page(1280, 900)
    yield p
    browser.send("Target.closeTarget", {"targetId": p.target})
