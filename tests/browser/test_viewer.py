"""The viewer page (OUT/viewer/index.html, written by writeViewer) in headless Chromium with
software WebGL: loads without console errors, draws every canvas, one camera for all canvases
after real mouse input, the fans' canvas from the Embree camera matches the Embree still, the page
fits 1280 px, the toggles change the picture, and a browser without WebGL gets a message."""

import json

import numpy as np

import images
from cdp import Browser
from conftest import MESH, WRITE_VIEWER, run
from checks import (MAX_CENTROID_PX, MIN_COVERAGE, MIN_MASK_IOU, MIN_SSIM, blank_images, cameras_agree,
                    canvas_pixels, embree_vs_canvas, open_viewer, wait_frames)


def test_page_loads_without_console_errors(page, fixtures):
    assert open_viewer(page, fixtures["page"]) is True
    assert page.evaluate("document.getElementById('pf-viewer').dataset.status") == "ready"
    assert page.evaluate("document.querySelectorAll('.pf-viewer canvas').length") == 4
    assert page.collect_errors() == []


def test_every_canvas_shows_its_model(page, fixtures):
    assert open_viewer(page, fixtures["page"]) is True
    for model in fixtures["manifest"]["models"]:
        pixels = canvas_pixels(page, model["name"])
        coverage = images.mask_of(images.grey(pixels)).mean()
        assert coverage > MIN_COVERAGE, (model["name"], coverage)
    # Every image of the page loaded (the standalone page has none; the report's are many).
    assert blank_images(page) == []
    assert page.collect_errors() == []


def test_a_scripted_orbit_zoom_and_pan_move_every_canvas_alike(page, fixtures):
    assert open_viewer(page, fixtures["page"]) is True
    before = page.evaluate("pfViewer.getCameras()")
    cameras_agree(before)
    names = [m["name"] for m in fixtures["manifest"]["models"]]
    gestures = [  # (canvas, what): orbit in one, zoom in another, pan in the third
        (names[1], lambda r: page.drag(r["x"] + 0.3 * r["width"], r["y"] + 0.5 * r["height"],
                                       r["x"] + 0.7 * r["width"], r["y"] + 0.4 * r["height"], steps=3)),
        (names[2], lambda r: page.wheel(r["x"] + r["width"] / 2, r["y"] + r["height"] / 2, 300)),
        (names[0], lambda r: page.drag(r["x"] + 0.5 * r["width"], r["y"] + 0.5 * r["height"],
                                       r["x"] + 0.6 * r["width"], r["y"] + 0.6 * r["height"], button="right",
                                       steps=3)),
    ]
    previous = before
    for name, gesture in gestures:
        gesture(page.viewport_rect(f'canvas[data-model="{name}"]'))
        wait_frames(page)
        now = page.evaluate("pfViewer.getCameras()")
        cameras_agree(now)
        assert now[0]["frame"] > previous[0]["frame"], f"{name}: the gesture redrew nothing"
        assert not np.allclose(now[0]["matrix"], previous[0]["matrix"]), f"{name}: the camera did not move"
        previous = now
    # The orbit turned the view about the target; the zoom changed the distance; the pan moved
    # the target.
    eye0, target0 = np.array(before[0]["eye"]), np.array(before[0]["target"])
    eye1, target1 = np.array(previous[0]["eye"]), np.array(previous[0]["target"])
    assert np.linalg.norm(target1 - target0) > 1e-4
    assert abs(np.linalg.norm(eye1 - target1) - np.linalg.norm(eye0 - target0)) > 1e-3
    assert page.collect_errors() == []


def test_the_fans_canvas_from_the_embree_camera_matches_the_embree_image(page, fixtures, capsys):
    assert open_viewer(page, fixtures["page"]) is True
    page.click('[data-action="embree-view-0"]')
    wait_frames(page)
    assert page.evaluate("location.hash") == "#embree-view-0"
    camera = fixtures["camera"]
    for c in page.evaluate("pfViewer.getCameras()"):
        assert np.allclose(c["eye"], camera["eye"], atol=1e-6) and np.allclose(c["target"], camera["target"], atol=1e-6)
        assert c["fov_deg"] == camera["fov_deg"] and c["aspect"] == camera["width"] / camera["height"]
    page.evaluate("scrollTo(0, 0)")
    result = embree_vs_canvas(page, fixtures["embree_fans"])
    with capsys.disabled():
        print("\nfans canvas vs Embree view 0:", json.dumps(result))
    assert result["iou"] >= MIN_MASK_IOU, result
    assert result["offset_px"] <= MAX_CENTROID_PX, result
    assert result["ssim"] >= MIN_SSIM, result
    # The URL hash alone opens the same view (from another page: a change of the hash alone would
    # be a navigation within the document).
    page.navigate("about:blank")
    page.navigate(fixtures["page"] + "#embree-view-0")
    assert page.evaluate("pfViewer.ready") is True
    c = page.evaluate("pfViewer.getCameras()")[1]
    assert np.allclose(c["eye"], camera["eye"], atol=1e-6)
    assert page.collect_errors() == []


def test_the_page_fits_a_1280_px_window(page, fixtures):
    assert open_viewer(page, fixtures["page"]) is True
    assert page.evaluate("document.documentElement.scrollWidth") <= 1280
    # Narrower windows wrap the grid instead of scrolling sideways.
    page.resize(800, 900)
    wait_frames(page)
    assert page.evaluate("document.documentElement.scrollWidth") <= 800
    assert page.collect_errors() == []


def test_shading_wireframe_and_distance_colours_change_the_picture(page, fixtures):
    assert open_viewer(page, fixtures["page"]) is True
    page.evaluate("scrollTo(0, 0)")
    base = canvas_pixels(page, "fans")
    assert np.ptp(base[:, :, :3].astype(int), axis=2).max() == 0, "shaded grey: R = G = B"
    views = {}
    for control, value in (("shading", "flat"), ("wireframe", True), ("distances", True)):
        setter = (f"document.querySelector('[data-control=\"{control}\"]').value = 'flat'" if value == "flat"
                  else f"document.querySelector('[data-control=\"{control}\"]').checked = true")
        page.evaluate(setter + f"; document.querySelector('[data-control=\"{control}\"]')"
                      ".dispatchEvent(new Event('change'))")
        wait_frames(page)
        views[control] = canvas_pixels(page, "fans")
    assert np.abs(views["shading"].astype(int) - base.astype(int)).mean() > 0.5, "flat shading changes the shades"
    # The wireframe lines are blue: blue above red where they are.
    wire = views["wireframe"].astype(int)
    assert ((wire[:, :, 2] - wire[:, :, 0]) > 40).mean() > 0.01
    # Distance colours: the reference keeps its grey (no distances); the fans get colours.
    coloured = views["distances"].astype(int)
    assert np.ptp(coloured[:, :, :3], axis=2).max() > 40
    legend = page.evaluate("document.querySelector('.pf-viewer-legend').innerText")
    scale = fixtures["manifest"]["colour_scale"]
    assert "model units" in legend and "distance" in legend
    assert f"{float('%.3g' % scale['max']):g}" in legend, (legend, scale["max"])
    assert page.evaluate("document.querySelector('.pf-viewer-legend').hidden") is False
    assert page.collect_errors() == []


def test_without_webgl_a_message_and_no_error(fixtures):
    b = Browser(extra_flags=["--disable-3d-apis"])
    try:
        p = b.new_page(1280, 900)
        assert open_viewer(p, fixtures["page"]) is False
        assert p.evaluate("document.getElementById('pf-viewer').dataset.status") == "no-webgl"
        assert p.evaluate("!document.querySelector('.pf-viewer-nowebgl').hidden")
        assert "WebGL is not available" in p.evaluate("document.querySelector('.pf-viewer-nowebgl').textContent")
        assert p.collect_errors() == []
    finally:
        b.close()


def test_printing_shows_no_viewer(page, fixtures):
    # Print (and browsers without WebGL) get the report's still images instead.
    assert open_viewer(page, fixtures["page"]) is True
    page.send("Emulation.setEmulatedMedia", {"media": "print"})
    assert page.evaluate("getComputedStyle(document.querySelector('.pf-viewer-section')).display") == "none"
    page.send("Emulation.setEmulatedMedia", {"media": ""})
    assert page.evaluate("getComputedStyle(document.querySelector('.pf-viewer-section')).display") != "none"


def test_a_camera_given_with_its_tilted_y_axis_orbits_about_the_world_axis(page, fixtures):
    # The report passes eval::Camera's own y axis as up (tilted 15 degrees by the elevation). The
    # view is the same with +y as up, and a horizontal drag turns about +y: the eye keeps its
    # height and its distance to the target.
    assert open_viewer(page, fixtures["page"]) is True
    camera = dict(fixtures["camera"])
    eye, target = np.array(camera["eye"]), np.array(camera["target"])
    forward = (target - eye) / np.linalg.norm(target - eye)
    tilted = np.array([0.0, 1.0, 0.0]) - forward[1] * forward
    camera["up"] = list(tilted / np.linalg.norm(tilted))
    page.evaluate("pfViewer.setCamera(%s)" % json.dumps(camera))
    placed = page.evaluate("pfViewer.getCameras()")[0]
    assert np.allclose(placed["eye"], camera["eye"], atol=1e-9)
    assert np.allclose(placed["up"], [0, 1, 0])
    r = page.viewport_rect('canvas[data-model="fans"]')
    page.drag(r["x"] + 0.3 * r["width"], r["y"] + 0.5 * r["height"], r["x"] + 0.7 * r["width"],
              r["y"] + 0.5 * r["height"], steps=3)
    wait_frames(page)
    moved = page.evaluate("pfViewer.getCameras()")[0]
    assert not np.allclose(moved["eye"], camera["eye"], atol=1e-3), "the drag turned the view"
    assert abs(moved["eye"][1] - camera["eye"][1]) < 1e-9, "orbit about +y keeps the eye's height"
    assert abs(np.linalg.norm(np.array(moved["eye"]) - target) - np.linalg.norm(eye - target)) < 1e-9
    assert page.collect_errors() == []


def test_seventeen_models_draw_sixteen_and_say_so(page, fixtures):
    # Chromium keeps 16 WebGL contexts per page: the 17th model's cell says it is not drawn, the
    # first 16 are (decimated to 2,000 triangles each, which the viewer's caption says).
    out = fixtures["dir"] / "seventeen"
    manifest = json.loads(run(WRITE_VIEWER, out, "-", "--triangle-budget", "2000",
                              *[f"m{i}={MESH}" for i in range(17)]))
    assert all(m["decimated"] and m["faces"] <= 2000 for m in manifest["models"])
    assert open_viewer(page, (out / "viewer" / "index.html").as_uri()) is True
    assert page.evaluate("document.querySelectorAll('.pf-viewer canvas').length") == 16
    for name in ("m0", "m15"):
        assert (canvas_pixels(page, name)[:, :, :3].max(axis=2) > 8).mean() > MIN_COVERAGE, name
    assert "Not drawn" in page.evaluate("document.querySelector('[data-model=\"m16\"]').textContent")
    assert "(decimated from 75,408)" in page.evaluate("document.querySelector('[data-model=\"m16\"]').textContent")
    assert page.collect_errors() == []
