"""What the browser tests check on a page: canvases' pixels, cameras, images, the Embree match."""

import math
import pathlib

import numpy as np

import images

# Fraction of a canvas that must show the model (not the black background): the bunny fills
# about a quarter of a view fitted with margin 1.15; 2 % fails only for an empty or broken view.
MIN_COVERAGE = 0.02
# Cameras of two canvases agree to float64 round-off (they are one object; this checks that every
# canvas was drawn again with it).
CAMERA_EPS = 1e-9
# The issue's target for the fans' canvas against the Embree image of the same camera.
MIN_SSIM = 0.8
# Silhouettes of the same camera: they overlap almost wholly, centroids within a pixel or two.
MIN_MASK_IOU = 0.9
MAX_CENTROID_PX = 2.0
# An image shows something when at least this fraction of it differs from its corner colour.
MIN_IMAGE_CONTENT = 0.005


def canvas_shot(page, name):
    """PNG screenshot of a canvas, clipped to the whole pixels inside it."""
    r = page.rect(f'canvas[data-model="{name}"]')
    x0, y0 = math.ceil(r["x"]), math.ceil(r["y"])
    rect = {"x": x0, "y": y0, "width": math.floor(r["x"] + r["width"]) - x0,
            "height": math.floor(r["y"] + r["height"]) - y0}
    return page.screenshot(rect)


def canvas_pixels(page, name):
    """RGBA pixels of the canvas's screenshot (decoded by Chromium: fast)."""
    return page.pixels(canvas_shot(page, name))


def cameras_agree(cameras):
    first = cameras[0]
    for c in cameras[1:]:
        for key in ("eye", "target", "up", "matrix"):
            assert np.allclose(c[key], first[key], atol=CAMERA_EPS, rtol=0), (key, c["name"], c[key], first[key])
        assert c["fov_deg"] == first["fov_deg"]
        assert c["frame"] == first["frame"], "every canvas drawn in the same frame"


def wait_frames(page, n=2):
    page.evaluate("new Promise(r => { let k = %d; const f = () => --k ? requestAnimationFrame(f) : r(); requestAnimationFrame(f); })" % n)


def open_viewer(page, url):
    """Loads `url` and waits until the viewer says it is ready; returns window.pfViewer.ready."""
    page.navigate(url)
    return page.evaluate("window.pfViewer ? window.pfViewer.ready : 'no pfViewer'")


def embree_vs_canvas(page, embree_png, name="fans"):
    """SSIM of the canvas of model `name`: its screenshot against the Embree still of the same camera, after
    resampling the still to the canvas's pixel grid (the same picture area: both cover the
    camera's full field of view), on the union of the silhouettes' bounding boxes."""
    canvas = images.grey(page.pixels(canvas_shot(page, name)))
    embree = images.resample(images.grey(page.pixels(pathlib.Path(embree_png).read_bytes())),
                             *canvas.shape)
    mask_c, mask_e = images.mask_of(canvas), images.mask_of(embree)
    iou = (mask_c & mask_e).sum() / (mask_c | mask_e).sum()
    offset = np.linalg.norm(images.centroid(mask_c) - images.centroid(mask_e))
    y0, y1, x0, x1 = images.bounding_box(mask_c | mask_e, pad=8)
    return {"ssim": images.ssim(canvas[y0:y1, x0:x1], embree[y0:y1, x0:x1]),
            "ssim_full": images.ssim(canvas, embree), "iou": float(iou), "offset_px": float(offset),
            "size": list(canvas.shape)}


def blank_images(page):
    """The images of the page that did not load or show one colour only (each one's screenshot,
    decoded by Chromium), as [src, why]."""
    # Folded sections (<details>) opened first, so that every picture is on the screen.
    found = page.evaluate("document.querySelectorAll('details').forEach(d => d.open = true);"
                          "[...document.images].map((i, k) => { i.dataset.pfIndex = k;"
                          " return [k, i.currentSrc || i.src, i.complete && i.naturalWidth > 0]; })")
    bad = []
    for index, src, loaded in found:
        if not loaded:
            bad.append([src, "not loaded"])
            continue
        r = page.rect(f'img[data-pf-index="{index}"]')
        if r["width"] < 2 or r["height"] < 2:
            bad.append([src, "not shown"])
            continue
        rgb = page.pixels(page.screenshot(r))[:, :, :3].reshape(-1, 3).astype(int)
        # Not one colour: some pixels differ from the first one by more than JPEG-like noise.
        if (np.abs(rgb - rgb[0]).max(axis=1) > 16).mean() < MIN_IMAGE_CONTENT:
            bad.append([src, "one colour"])
    return bad
