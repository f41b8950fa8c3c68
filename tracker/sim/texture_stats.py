"""Image statistics that say whether a rendered Navcam image looks like Mars: power spectrum slope, band
contrast at 1-30 px, bright/dark patch ratio, the density of pebble-sized blobs, and how fast a 21 x 21
template of the ground decorrelates when the image rolls or magnifies (what VTT's roll compensation and
template magnification are there for), and the same for templates on rocks (what VTT tracks) at the warps
one 10 % step gives: the pass-by's per-update roll (4-8 deg) and an uncompensated 5-10 % range step.

Pure functions of a (h, w) image array and a ground mask; the same code measures the real Spirit
products (`vtt texture-stats`) and the simulator's images, so the two are compared like for like.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from tracker.errors import TrackingError

CONTRAST_SCALES_PX = (1.0, 3.0, 10.0, 30.0)
#: (name, roll deg, magnification) of the template warps whose NCC is measured
TEMPLATE_WARPS: tuple[tuple[str, float, float], ...] = (
    ("ncc_roll_4deg", 4.0, 1.0), ("ncc_roll_10deg", 10.0, 1.0), ("ncc_mag_1.1", 0.0, 1.1), ("ncc_mag_1.2", 0.0, 1.2))
#: the same for 21 x 21 templates on rocks: a 10 % step's roll (at most 4-5 deg in the pass-by, 8 deg for
#: margin) and the magnification a 5 or 10 % range step leaves when it is not compensated (paper 2.2)
ROCK_WARPS: tuple[tuple[str, float, float], ...] = (
    ("rock_ncc_roll_4deg", 4.0, 1.0), ("rock_ncc_roll_8deg", 8.0, 1.0), ("rock_ncc_mag_1.05", 0.0, 1.05),
    ("rock_ncc_mag_1.1", 0.0, 1.1))
_ROCK_OFFSETS_PX = (-4, 0, 4)  # each rock: the 3 x 3 templates around its centre (a pick is not exact)
_TEMPLATE_PX = 21  # the paper's template (2.7)
_TEMPLATE_SEARCH_PX = 3
_TEMPLATE_POINTS = 300
_TILE_PX = 128
_DARK_SURROUND_PX = 20.0
_SLOPE_BAND = (1.0 / 64.0, 1.0 / 4.0)  # cycles per pixel: above the shading scales, below ICER's cut


@dataclass(frozen=True)
class TextureStats:
    """Statistics of the ground in one image.

    psd_slope : slope of the radially averaged power spectrum, log P against log f, over 1/64 - 1/4
        cycles/px (natural terrain: about -2 to -3)
    contrast : band contrast at 1, 3, 10, 30 px: std of the difference of Gaussians (s, 2 s), each taken
        over the ground pixels only (normalized convolution), over the mean brightness
    bright_dark_ratio : 90th over 10th percentile of the 9 x 9 px local mean (rocks against soil)
    pebbles_per_kpx : dark or bright blobs 2-4 px across (|DoG(1.5, 3)| peaks above 5 noise sigmas)
        per 1000 ground pixels
    template_ncc : for each of TEMPLATE_WARPS, the median NCC of 21 x 21 ground templates rolled or
        magnified about their centre against the unwarped image (best within +/-3 px), over 300 points
    dark_fraction : share of the ground pixels darker than half their surroundings (the ground's mean
        within a Gaussian of 20 px): rock flanks turned from the sun, deep shadows
    """

    psd_slope: float
    contrast: tuple[float, ...]
    bright_dark_ratio: float
    pebbles_per_kpx: float
    template_ncc: tuple[float, ...] = ()
    dark_fraction: float = float("nan")

    def to_dict(self) -> dict[str, object]:
        d = asdict(self)
        d["contrast"] = {f"{s:g}px": c for s, c in zip(CONTRAST_SCALES_PX, self.contrast, strict=True)}
        d["template_ncc"] = {name: v for (name, _, _), v in zip(TEMPLATE_WARPS, self.template_ncc, strict=True)}
        return d


def _blur_within(img: np.ndarray, weight: np.ndarray, s_px: float) -> np.ndarray:
    """Gaussian blur of the image over the masked pixels only (normalized convolution): a bright sky
    or the rover's deck next to the ground does not leak into the ground's band values."""
    num = cv2.GaussianBlur(img * weight, (0, 0), s_px)
    den = cv2.GaussianBlur(weight, (0, 0), s_px)
    return num / np.maximum(den, 1e-6)


def _dog(img: np.ndarray, s_px: float, weight: np.ndarray | None = None) -> np.ndarray:
    if weight is None:
        weight = np.ones_like(img)
    return _blur_within(img, weight, s_px) - _blur_within(img, weight, 2.0 * s_px)


def psd_slope(img: np.ndarray, mask: np.ndarray) -> float:
    """Power-spectrum slope over the ground tiles (128 x 128, fully on the ground, Hann window)."""
    win = np.outer(np.hanning(_TILE_PX), np.hanning(_TILE_PX))
    f = np.hypot(*np.meshgrid(np.fft.fftfreq(_TILE_PX), np.fft.fftfreq(_TILE_PX)))
    bins = np.geomspace(_SLOPE_BAND[0], _SLOPE_BAND[1], 12)
    power = np.zeros(len(bins) - 1)
    n = 0
    h, w = img.shape
    for y in range(0, h - _TILE_PX + 1, _TILE_PX):
        for x in range(0, w - _TILE_PX + 1, _TILE_PX):
            if not mask[y:y + _TILE_PX, x:x + _TILE_PX].all():
                continue
            t = img[y:y + _TILE_PX, x:x + _TILE_PX]
            t = (t - t.mean()) * win
            p = np.abs(np.fft.fft2(t)) ** 2
            idx = np.digitize(f, bins) - 1
            for k in range(len(bins) - 1):
                power[k] += p[idx == k].mean()
            n += 1
    if n == 0:
        raise TrackingError("no 128 x 128 tile lies wholly on the ground: cannot measure the spectrum")
    centres = np.sqrt(bins[:-1] * bins[1:])
    slope, _ = np.polyfit(np.log(centres), np.log(power / n), 1)
    return float(slope)


def _warped_ncc(img: np.ndarray, y: int, x: int, roll_deg: float, mag: float) -> float:
    """NCC of the 21 x 21 template at (y, x) (at least 30 px from the image edge), rolled and magnified
    about its centre, against the unwarped image around the point (best within +/-3 px)."""
    h = _TEMPLATE_PX // 2
    r = h + _TEMPLATE_SEARCH_PX
    big = img[y - 30:y + 31, x - 30:x + 31]
    m = cv2.getRotationMatrix2D((30.0, 30.0), roll_deg, mag)
    tpl = cv2.warpAffine(big, m, (61, 61), flags=cv2.INTER_LINEAR)[30 - h:31 + h, 30 - h:31 + h]
    win = big[30 - r:31 + r, 30 - r:31 + r]
    return float(cv2.matchTemplate(win, tpl, cv2.TM_CCOEFF_NORMED).max())


def template_decorrelation(img: np.ndarray, points_yx: np.ndarray) -> tuple[float, ...]:
    """Median NCC, for each of TEMPLATE_WARPS, of the 21 x 21 template at each point (y, x) (at least
    30 px from the image edge) warped about its centre, against the unwarped image around the point."""
    return tuple(float(np.median([_warped_ncc(img, int(y), int(x), roll, mag) for y, x in points_yx]))
                 for _, roll, mag in TEMPLATE_WARPS)


def rock_template_ncc(image: np.ndarray, rock_centres_yx: np.ndarray) -> tuple[float, ...]:
    """For each of ROCK_WARPS, the median over rocks of each rock's median NCC of the nine 21 x 21
    templates 4 px apart around its centre (y, x), warped about their centres. Raises `TrackingError`
    with no rock, or a rock within 34 px of the image edge."""
    img = np.asarray(image, dtype=np.float32)
    centres = np.asarray(rock_centres_yx, dtype=int).reshape(-1, 2)
    if len(centres) == 0:
        raise TrackingError("no rock to measure the rock templates on")
    margin = 30 + max(_ROCK_OFFSETS_PX)
    h, w = img.shape
    far = (centres[:, 0] < margin) | (centres[:, 0] >= h - margin) | (centres[:, 1] < margin) | (centres[:, 1] >= w - margin)
    if far.any():
        y, x = centres[np.argmax(far)]
        raise TrackingError(f"rock centre ({y}, {x}) lies within {margin} px of the {w} x {h} image's edge")
    out = []
    for _, roll, mag in ROCK_WARPS:
        per_rock = [np.median([_warped_ncc(img, int(y) + dy, int(x) + dx, roll, mag)
                               for dy in _ROCK_OFFSETS_PX for dx in _ROCK_OFFSETS_PX]) for y, x in centres]
        out.append(float(np.median(per_rock)))
    return tuple(out)


def texture_stats(image: np.ndarray, ground_mask: np.ndarray | None = None) -> TextureStats:
    """The statistics of the ground pixels of an image (DN, any scale); mask (h, w) bool, default all."""
    img = np.asarray(image, dtype=np.float32)
    if img.ndim != 2 or min(img.shape) < _TILE_PX:
        raise TrackingError(f"texture statistics need a 2-D image at least {_TILE_PX} px on a side, got {img.shape}")
    mask = np.ones(img.shape, bool) if ground_mask is None else np.asarray(ground_mask, bool)
    # keep away from the mask's edge (sky line, rover deck): the filters would mix them in
    inner = cv2.erode(mask.astype(np.uint8), np.ones((61, 61), np.uint8)).astype(bool)
    if inner.sum() < 10_000:
        raise TrackingError(f"only {int(inner.sum())} ground pixels away from the mask edge (need 10000)")
    mean = float(img[inner].mean())
    weight = mask.astype(np.float32)
    contrast = tuple(float(_dog(img, s, weight)[inner].std() / mean) for s in CONTRAST_SCALES_PX)
    local = cv2.blur(img * weight, (9, 9)) / np.maximum(cv2.blur(weight, (9, 9)), 1e-6)
    dark = float(np.mean(img[inner] < 0.5 * _blur_within(img, weight, _DARK_SURROUND_PX)[inner]))
    p10, p90 = np.percentile(local[inner], [10, 90])
    # pebbles: extrema of a 1.5-3 px DoG standing 5 noise sigmas out (noise from the finest band's MAD)
    d = _dog(img, 1.5, weight)
    fine = _dog(img, 0.5, weight)[inner]
    noise = 1.4826 * float(np.median(np.abs(fine - np.median(fine)))) * 3.0 + 1e-6
    peak = (np.abs(d) >= cv2.dilate(np.abs(d), np.ones((5, 5), np.uint8))) & (np.abs(d) > 5.0 * noise) & inner
    away = inner.copy()  # whole 61 x 61 warp boxes inside the image
    away[:30] = away[-30:] = False
    away[:, :30] = away[:, -30:] = False
    ys, xs = np.nonzero(away)
    pick = np.random.default_rng(0).choice(len(ys), size=min(_TEMPLATE_POINTS, len(ys)), replace=False)
    return TextureStats(psd_slope=psd_slope(img, mask), contrast=contrast,
                        bright_dark_ratio=float(p90 / max(p10, 1e-6)),
                        pebbles_per_kpx=float(1000.0 * peak.sum() / inner.sum()),
                        template_ncc=template_decorrelation(img, np.stack([ys[pick], xs[pick]], axis=1)),
                        dark_fraction=dark)
