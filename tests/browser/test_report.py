"""The report page of `pointfan report` (on the fixtures' folder: fans, a baseline, evaluate) in
headless Chromium: loads with no console error, every image and every viewer canvas shows
something, one camera for all canvases after a real orbit, the fans' canvas from the report's
Embree camera matches evaluate's Embree still of that camera, the page fits 1280 px, and a copy of
the folder opened elsewhere works alike. Skipped while this build has no `pointfan report`."""

import json
import shutil
import subprocess

import numpy as np
import pytest

from checks import (MAX_CENTROID_PX, MIN_COVERAGE, MIN_MASK_IOU, MIN_SSIM, blank_images, cameras_agree,
                    canvas_pixels, embree_vs_canvas, open_viewer, wait_frames)
from conftest import EVALUATE_SIZE, POINTFAN, render_camera, run


@pytest.fixture(scope="module")
def report(fixtures):
    listed = subprocess.run([str(POINTFAN), "--help"], capture_output=True, text=True).stdout
    if not any(line.split()[:1] == ["report"] for line in listed.splitlines()):
        pytest.skip("this pointfan has no `report` command (tests/browser/test_viewer.py covers the "
                    "viewer's own page)")
    d = fixtures["dir"]
    out = d.parent / (d.name + "-report")
    run(POINTFAN, "report", d, "--out", out, "--quiet", "--json", d.parent / (d.name + "-report.json"))
    text = (out / "viewer" / "manifest.js").read_text()
    manifest = json.loads(text[text.index("=") + 1:].strip().rstrip(";"))
    return {"dir": out, "page": (out / "report.html").as_uri(), "manifest": manifest}


def test_the_report_loads_without_console_errors(page, report):
    assert open_viewer(page, report["page"]) is True
    assert page.evaluate("document.getElementById('pf-viewer').dataset.status") == "ready"
    assert page.collect_errors() == []


def test_every_image_and_canvas_of_the_report_shows_something(page, report):
    assert open_viewer(page, report["page"]) is True
    assert page.evaluate("document.images.length") > 0
    assert blank_images(page) == []
    names = page.evaluate("[...document.querySelectorAll('.pf-viewer canvas')].map(c => c.dataset.model)")
    assert sorted(names) == sorted(m["name"] for m in report["manifest"]["models"])
    for name in names:
        pixels = canvas_pixels(page, name)
        assert (pixels[:, :, :3].max(axis=2) > 8).mean() > MIN_COVERAGE, name
    assert page.collect_errors() == []


def test_an_orbit_in_the_report_moves_every_canvas_alike(page, report):
    assert open_viewer(page, report["page"]) is True
    before = page.evaluate("pfViewer.getCameras()")
    name = before[-1]["name"]
    r = page.viewport_rect(f'canvas[data-model="{name}"]')
    page.drag(r["x"] + 0.3 * r["width"], r["y"] + 0.5 * r["height"], r["x"] + 0.6 * r["width"],
              r["y"] + 0.3 * r["height"], steps=3)
    wait_frames(page)
    after = page.evaluate("pfViewer.getCameras()")
    cameras_agree(after)
    assert not np.allclose(after[0]["matrix"], before[0]["matrix"])
    assert page.collect_errors() == []


def test_the_reports_fans_canvas_matches_evaluates_embree_still(page, report, fixtures, capsys):
    camera = report["manifest"]["camera"]
    # The report's camera is evaluate's view 0 (orbit cameras around the reference at its size).
    expected = render_camera(*fixtures["reference_box"], size=EVALUATE_SIZE)
    assert np.allclose(camera["eye"], expected["eye"], atol=1e-6), (camera, expected)
    assert camera["width"] == EVALUATE_SIZE and camera["fov_deg"] == expected["fov_deg"]
    assert open_viewer(page, report["page"] + "#embree-view-0") is True
    result = embree_vs_canvas(page, fixtures["dir"] / "eval" / "fans-v00-shaded.png")
    with capsys.disabled():
        print("\nreport: fans canvas vs evaluate's Embree view 0:", json.dumps(result))
    assert result["iou"] >= MIN_MASK_IOU, result
    assert result["offset_px"] <= MAX_CENTROID_PX, result
    assert result["ssim"] >= MIN_SSIM, result


def test_the_report_fits_a_1280_px_window(page, report):
    assert open_viewer(page, report["page"]) is True
    assert page.evaluate("document.documentElement.scrollWidth") <= 1280


def test_a_copy_of_the_report_folder_works_on_its_own(page, report, tmp_path):
    copy = tmp_path / "copied-report"
    shutil.copytree(report["dir"], copy)
    assert open_viewer(page, (copy / "report.html").as_uri()) is True
    assert blank_images(page) == []
    # Nothing of the page comes from outside the copy (file:// pages get no resource timings:
    # the addresses in the document are checked).
    outside = page.evaluate(
        "[...document.querySelectorAll('script[src], link[href], img, source, iframe, object, embed')]"
        ".map(e => e.src || e.href || e.data || '').filter(u => u && !u.startsWith(%s)"
        " && !u.startsWith('data:') && !u.startsWith('#'))" % json.dumps(copy.as_uri()))
    assert outside == []
    assert page.collect_errors() == []
