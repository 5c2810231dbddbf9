"""Area resampling and SSIM in NumPy, for comparing screenshots with Embree images (Debian's
Python here has NumPy but neither Pillow nor OpenCV; PNGs are decoded by Chromium, cdp.Page.pixels)."""

import numpy as np


def grey(image):
    """Luma of an (h, w, c) image as float64 in [0, 255]; alpha is ignored."""
    image = image.astype(np.float64)
    if image.shape[2] in (1, 2):
        return image[:, :, 0]
    return 0.299 * image[:, :, 0] + 0.587 * image[:, :, 1] + 0.114 * image[:, :, 2]


def _area_matrix(n_in, n_out):
    """(n_out, n_in) weights: output pixel i averages input [i, i + 1) * n_in / n_out."""
    m = np.zeros((n_out, n_in))
    scale = n_in / n_out
    for i in range(n_out):
        lo, hi = i * scale, (i + 1) * scale
        for j in range(int(np.floor(lo)), min(n_in, int(np.ceil(hi)))):
            m[i, j] = min(hi, j + 1) - max(lo, j)
    return m / m.sum(axis=1, keepdims=True)


def resample(image, height, width):
    """A 2-D image resampled to (height, width) by area averaging (each output pixel covers the
    same part of the picture as in the input: pixel grids aligned at the edges)."""
    return _area_matrix(image.shape[0], height) @ image @ _area_matrix(image.shape[1], width).T


def _gaussian_blur(image, sigma=1.5, radius=5):
    x = np.arange(-radius, radius + 1)
    k = np.exp(-x * x / (2 * sigma * sigma))
    k /= k.sum()
    padded = np.pad(image, radius, mode="reflect")
    rows = sum(k[i] * padded[:, i:i + image.shape[1]] for i in range(2 * radius + 1))
    return sum(k[i] * rows[i:i + image.shape[0], :] for i in range(2 * radius + 1))


def ssim(a, b):
    """Mean SSIM (Wang et al. 2004: 11x11 Gaussian window, sigma 1.5, K1 0.01, K2 0.03, range 255)
    of two grey images of one size, as OpenCV's quality module and eval/image_metrics compute it."""
    c1, c2 = (0.01 * 255) ** 2, (0.03 * 255) ** 2
    mu_a, mu_b = _gaussian_blur(a), _gaussian_blur(b)
    var_a = _gaussian_blur(a * a) - mu_a ** 2
    var_b = _gaussian_blur(b * b) - mu_b ** 2
    cov = _gaussian_blur(a * b) - mu_a * mu_b
    s = ((2 * mu_a * mu_b + c1) * (2 * cov + c2)) / ((mu_a ** 2 + mu_b ** 2 + c1) * (var_a + var_b + c2))
    return float(s.mean())


def mask_of(image, threshold=8):
    """Where an image with a black background shows something (grey level above `threshold`)."""
    return image > threshold


def centroid(mask):
    ys, xs = np.nonzero(mask)
    return np.array([ys.mean(), xs.mean()])


def bounding_box(mask, pad=0):
    ys, xs = np.nonzero(mask)
    return (max(0, ys.min() - pad), min(mask.shape[0], ys.max() + 1 + pad),
            max(0, xs.min() - pad), min(mask.shape[1], xs.max() + 1 + pad))
