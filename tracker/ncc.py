"""Normalised cross-correlation (paper eq. 7): the direct full-resolution search, the 2 x 2 coarse-to-fine
search the rover runs, and OpenCV's matchTemplate as the benchmark baseline.

Every search returns an `NccMatch` whose `(x_px, y_px)` is the subpixel image position of the TEMPLATE
CENTRE, with `(0, 0)` the centre of the image's upper-left pixel; a window whose upper-left pixel is
(u, v) has its centre at (u + (tw - 1) / 2, v + (th - 1) / 2) for a tw x th template.

Score map conventions shared by all searches (and by `tracker.stereo`):
- `scores[v, u]` is eq. (7) for the window with upper-left pixel (u, v);
- a flat (zero-variance) window scores 0, never NaN; a flat template raises `TrackingError`;
- the subpixel peak is a 2D quadratic least-squares fit to the 3 x 3 scores around the best window,
  falling back to a parabola through the 3 scores along an axis when the 2D fit is not a maximum, and
  to no offset along an axis where the best window lies on the edge of the score map;
- `sharpness` is the peak score minus the mean of its (up to 8) neighbours in the score map at the
  resolution of the final pass: about 0.01-0.2 for a good textured match, near 0 on a plateau;
- `second_score` is the best score farther than `exclusion_radius_px` (Chebyshev distance, about half
  a template) from the peak, or -1 if the map has no such window: close to `score` means ambiguous.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from tracker.errors import TrackingError

# A window (or template) whose variance is below this fraction of the squared image scale is flat.
# Far above float64 rounding of the running sums, far below any texture a 12-bit camera records.
_FLAT_REL_VAR = 1e-12
# OpenCV scores at least this large are checked for a flat window (see _cv_scores).
_SUSPECT_SCORE = 1.0 - 1e-6
# Rows of windows handled per block in the direct search (bounds its temporary arrays to a few MB).
_DIRECT_BLOCK_ROWS = 16
# Hill-climbing steps of the fine pass when the best window lands on the edge of the fine window.
_FINE_MAX_STEPS = 8


@dataclass(frozen=True)
class NccMatch:
    """The best match of a template in an image.

    x_px, y_px : subpixel image position of the template centre ((0, 0) = centre of upper-left pixel)
    score : eq. (7) at the best window, in [-1, 1]
    second_score : best score farther than about half a template from the peak, or -1 if none
        (coarse-to-fine: taken from the coarse map, so comparable only to other coarse values)
    sharpness : peak minus the mean of its neighbours in the final score map (see the module docstring)
    n_positions : number of windows at which eq. (7) was evaluated, over all passes
    """

    x_px: float
    y_px: float
    score: float
    second_score: float
    sharpness: float
    n_positions: int

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x_px, self.y_px)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


# ----- input checks ------------------------------------------------------------------------------

def as_float32_image(array: Any, name: str) -> np.ndarray:
    """A 2D finite float32 array from `array` (uint16, float, ...), refusing anything else."""
    a32, is_float = _float32_2d(array, name)
    # The float64 mean of finite float32 pixels is finite, a NaN or an infinity makes it NaN or infinite:
    # one OpenCV reduction instead of numpy's boolean array.
    if is_float:
        _check_finite(cv2.mean(a32)[0], name)
    return a32


def _float32_2d(array: Any, name: str) -> tuple[np.ndarray, bool]:
    """A contiguous 2D float32 array from `array`, and whether it came as floats (which may hold NaN)."""
    a = np.asarray(array)
    if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 1:
        raise TrackingError(f"{name} must be a 2D image (lines, samples), got shape {a.shape}")
    return np.ascontiguousarray(a if a.dtype == np.float32 else a.astype(np.float32)), a.dtype.kind == "f"


def _check_finite(mean: float, name: str) -> None:
    """Refuse an array whose float64 mean (of float32 pixels) says it holds a NaN or an infinity."""
    if not math.isfinite(mean):
        raise TrackingError(f"{name} has NaN or infinite pixels: NCC needs finite values")


def _prepare(image: Any, template: Any) -> tuple[np.ndarray, np.ndarray]:
    """Float32 copies of both with their means removed (eq. 7 ignores offsets; OpenCV's float32
    correlation is ~1000x more precise without the DC), after the shape and flat-template checks."""
    img = as_float32_image(image, "image")
    tpl = as_float32_image(template, "template")
    tpl_mean = _check_pair(img, tpl)
    return img - np.float32(cv2.mean(img)[0]), tpl - np.float32(tpl_mean)


def _check_pair(image: np.ndarray, template: np.ndarray) -> float:
    """Refuse a template larger than the image or flat; returns the template's mean (float64 sums).

    image, template : float32 2D arrays (OpenCV's reductions: one call each instead of numpy's three).
    """
    th, tw = template.shape
    ih, iw = image.shape
    if th > ih or tw > iw:
        raise TrackingError(f"template {th} x {tw} is larger than the search image {ih} x {iw}")
    mean, flat_var = _mean_if_textured(template)
    _check_finite(mean, "template")
    if flat_var is not None:
        raise TrackingError(
            f"template ({th} x {tw}) is flat (variance {flat_var:.3g}): nothing to track; pick a textured target")
    return mean


def _mean_if_textured(template: np.ndarray) -> tuple[float, float | None]:
    """The float32 template's mean, and its variance when it is flat (None when it has texture)."""
    lo, hi, _, _ = cv2.minMaxLoc(template)
    mean, std = cv2.meanStdDev(template)
    var = float(std[0, 0]) ** 2
    if hi == lo or var <= _FLAT_REL_VAR * max(lo * lo, hi * hi):
        return float(mean[0, 0]), var
    return float(mean[0, 0]), None


# ----- score maps --------------------------------------------------------------------------------

def ncc_score_map(image: Any, template: Any) -> np.ndarray:
    """Eq. (7) at every window, by OpenCV: float32 (ih - th + 1, iw - tw + 1), flat windows 0.

    image, template : 2D arrays (any real dtype); the template must not be flat (`TrackingError`).
    """
    img, tpl = _prepare(image, template)
    return _cv_scores(img, tpl)


def _cv_scores(img: np.ndarray, tpl: np.ndarray) -> np.ndarray:
    return _cv_scores_peak(img, tpl)[0]


def _cv_scores_peak(img: np.ndarray, tpl: np.ndarray) -> tuple[np.ndarray, int, int]:
    """OpenCV's eq. 7 map with flat windows 0, and the (line, sample) of its first maximum."""
    scores = cv2.matchTemplate(img, tpl, cv2.TM_CCOEFF_NORMED)
    # OpenCV returns exactly 0 for a window of zero variance, but +-1 for one whose variance is lost in
    # rounding (its numerator and denominator both ~0): check only those, by the direct variance.
    lo, hi, _, (ix, iy) = cv2.minMaxLoc(scores)
    if max(-lo, hi) < _SUSPECT_SCORE:
        # minMaxLoc reports the first maximum in row-major order, as np.argmax
        return scores, iy, ix
    suspect = np.abs(scores) >= _SUSPECT_SCORE
    th, tw = tpl.shape
    flat_var = _FLAT_REL_VAR * float(np.max(np.abs(img))) ** 2
    for v, u in zip(*np.nonzero(suspect), strict=True):
        if np.var(img[v:v + th, u:u + tw], dtype=np.float64) <= flat_var:
            scores[v, u] = 0.0
    np.clip(scores, -1.0, 1.0, out=scores)
    iy, ix = _argmax2(scores)
    return scores, iy, ix


def ncc_direct_score_map(image: Any, template: Any) -> np.ndarray:
    """Eq. (7) computed directly per window (no FFT, no running sums): float64, flat windows 0.

    The honest reference: for every window J, N = sum((I - Ibar)(J - Jbar)) /
    sqrt(sum((I - Ibar)^2) sum((J - Jbar)^2)), vectorised over blocks of windows.
    """
    img, tpl = _prepare(image, template)
    return _direct_scores(img, tpl)


def _direct_scores(img: np.ndarray, tpl: np.ndarray) -> np.ndarray:
    th, tw = tpl.shape
    t = tpl.astype(np.float64)
    tc = t - t.mean()
    tss = float(np.sum(tc * tc))
    x = img.astype(np.float64)
    scale = float(np.max(np.abs(x - x.mean())))
    windows = sliding_window_view(x, (th, tw))  # (oh, ow, th, tw), a view
    oh, ow = windows.shape[:2]
    scores = np.zeros((oh, ow))
    for r0 in range(0, oh, _DIRECT_BLOCK_ROWS):
        block = windows[r0:r0 + _DIRECT_BLOCK_ROWS]
        jc = block - block.mean(axis=(2, 3), keepdims=True)
        num = np.einsum("ijkl,kl->ij", jc, tc)
        jss = np.einsum("ijkl,ijkl->ij", jc, jc)
        ok = jss > _FLAT_REL_VAR * scale * scale * th * tw
        scores[r0:r0 + _DIRECT_BLOCK_ROWS][ok] = num[ok] / np.sqrt(jss[ok] * tss)
    np.clip(scores, -1.0, 1.0, out=scores)
    return scores


# ----- peak analysis -----------------------------------------------------------------------------

def subpixel_offset(scores: np.ndarray, iy: int, ix: int) -> tuple[float, float]:
    """(dx, dy) in [-0.5, 0.5] of the quadratic peak around the integer maximum scores[iy, ix]."""
    h, w = scores.shape
    in_x = 0 < ix < w - 1
    in_y = 0 < iy < h - 1
    if in_x and in_y:
        # Python floats: on nine numbers, numpy's per-call cost is most of the time.
        return _subpixel_inside(scores[iy - 1:iy + 2, ix - 1:ix + 2].tolist())
    dx = _parabola(scores[iy, ix - 1], scores[iy, ix], scores[iy, ix + 1]) if in_x else 0.0
    dy = _parabola(scores[iy - 1, ix], scores[iy, ix], scores[iy + 1, ix]) if in_y else 0.0
    return dx, dy


def _subpixel_inside(block: list[list[float]]) -> tuple[float, float]:
    """`subpixel_offset` of a peak inside the map, from its 3 x 3 scores (rows of Python floats)."""
    (n00, n01, n02), (n10, n11, n12), (n20, n21, n22) = block
    col0, col1, col2 = n00 + n10 + n20, n01 + n11 + n21, n02 + n12 + n22
    row0, row1, row2 = n00 + n01 + n02, n10 + n11 + n12, n20 + n21 + n22
    # Least-squares f = a + b x + c y + d x^2 + e x y + g y^2 on the 3 x 3 grid x, y in {-1, 0, 1}.
    b = (col2 - col0) / 6.0
    c = (row2 - row0) / 6.0
    d = (col2 + col0 - 2.0 * col1) / 6.0
    g = (row2 + row0 - 2.0 * row1) / 6.0
    e = (n22 + n00 - n02 - n20) / 4.0
    det = 4.0 * d * g - e * e
    if d < 0.0 and det > 0.0:
        dx = (-2.0 * g * b + e * c) / det
        dy = (-2.0 * d * c + e * b) / det
        if abs(dx) <= 1.0 and abs(dy) <= 1.0:
            return min(max(dx, -0.5), 0.5), min(max(dy, -0.5), 0.5)
    return _parabola(n10, n11, n12), _parabola(n01, n11, n21)


def _parabola(left: float, centre: float, right: float) -> float:
    denom = float(left) - 2.0 * float(centre) + float(right)
    if denom >= 0.0:
        return 0.0
    return min(max(0.5 * (float(left) - float(right)) / denom, -0.5), 0.5)


def _sharpness(scores: np.ndarray, iy: int, ix: int) -> float:
    y0, y1 = max(0, iy - 1), min(scores.shape[0], iy + 2)
    x0, x1 = max(0, ix - 1), min(scores.shape[1], ix + 2)
    block = scores[y0:y1, x0:x1]
    n = block.size - 1
    if n <= 0:
        return 0.0
    return float(scores[iy, ix] - (float(block.sum()) - float(scores[iy, ix])) / n)


def second_best(scores: np.ndarray, iy: int, ix: int, exclusion_radius_px: int) -> float:
    """Best score with Chebyshev distance > exclusion_radius_px from (ix, iy), or -1 if none."""
    return _second_best_in_place(scores.copy(), iy, ix, exclusion_radius_px)


def _second_best_in_place(scores: np.ndarray, iy: int, ix: int, exclusion_radius_px: int) -> float:
    """`second_best` on a map the caller no longer needs (its excluded square is overwritten)."""
    scores[max(0, iy - exclusion_radius_px):iy + exclusion_radius_px + 1,
           max(0, ix - exclusion_radius_px):ix + exclusion_radius_px + 1] = -np.inf
    best = float(cv2.minMaxLoc(scores)[1])  # the map is float32 and has no NaN: numpy's max, at less cost
    return best if best != -np.inf else -1.0


def _argmax2(scores: np.ndarray) -> tuple[int, int]:
    """(line, sample) of the first maximum in row-major order, as np.argmax."""
    iy, ix = divmod(int(scores.argmax()), scores.shape[1])
    return iy, ix


def _match_from_map(scores: np.ndarray, template_shape: tuple[int, int], *, offset_xy: tuple[int, int] = (0, 0),
                    second_score: float | None = None, n_positions: int | None = None,
                    peak: tuple[int, int] | None = None) -> NccMatch:
    """The match at the map's best window (`peak` = its (line, sample) when the caller has it)."""
    th, tw = template_shape
    iy, ix = _argmax2(scores) if peak is None else peak
    if second_score is None:
        second_score = second_best(scores, iy, ix, max(th, tw) // 2)
    h, w = scores.shape
    if 0 < iy < h - 1 and 0 < ix < w - 1:
        # the subpixel fit and the eight neighbours' mean from one read of the 3 x 3 scores as Python
        # floats (numpy's per-call cost dominates on nine numbers)
        block = scores[iy - 1:iy + 2, ix - 1:ix + 2].tolist()
        dx, dy = _subpixel_inside(block)
        score = block[1][1]
        sharpness = score - (sum(block[0]) + sum(block[1]) + sum(block[2]) - score) / 8.0
    else:
        dx, dy = subpixel_offset(scores, iy, ix)
        score, sharpness = float(scores[iy, ix]), _sharpness(scores, iy, ix)
    return NccMatch(float(offset_xy[0] + ix + dx + 0.5 * (tw - 1)), float(offset_xy[1] + iy + dy + 0.5 * (th - 1)),
                    score, float(second_score), sharpness, int(scores.size if n_positions is None else n_positions))


# ----- the three searches ------------------------------------------------------------------------

def ncc_full_res(image: Any, template: Any) -> NccMatch:
    """The paper's "NCC full res.": eq. (7) computed directly at every window of `image`.

    image : (ih, iw) search area, any real dtype; template : (th, tw), smaller. Slow on purpose: it is the
    reference the fast searches are checked and benchmarked against.
    """
    img, tpl = _prepare(image, template)
    return _match_from_map(_direct_scores(img, tpl), tpl.shape)


def ncc_opencv(image: Any, template: Any) -> NccMatch:
    """Full-resolution search with cv2.matchTemplate(TM_CCOEFF_NORMED) (= eq. 7), the benchmark baseline."""
    img, tpl = _prepare(image, template)
    return _match_from_map(_cv_scores(img, tpl), tpl.shape)


def _downsample(a: np.ndarray, f: int) -> np.ndarray:
    """Area average over f x f blocks, dropping the last partial row/column of blocks."""
    h, w = (a.shape[0] // f) * f, (a.shape[1] // f) * f
    return cv2.resize(a[:h, :w], (w // f, h // f), interpolation=cv2.INTER_AREA)


class _Coarse(NamedTuple):
    """The coarse pass's answer: the full-res upper-left (u0, v0) of its best window, its second score,
    the windows it evaluated, and the offset it took off the image (the fine pass takes off the same)."""

    u0: int
    v0: int
    second_score: float
    n_positions: int
    offset: np.float32


def _coarse_pass(img: np.ndarray, tpl: np.ndarray, f: int) -> _Coarse | None:
    """Coarse search of the zero-mean `tpl` in `img` (float32, offset not removed), None if unusable."""
    th, tw = tpl.shape
    if th // f < 3 or tw // f < 3:
        return None
    ci, ct = _downsample(img, f), _downsample(tpl, f)
    if ct.shape[0] > ci.shape[0] or ct.shape[1] > ci.shape[1]:
        return None
    # Eq. 7 ignores offsets; OpenCV's float32 correlation is ~1000x more precise without the DC. The
    # down-sampled image's mean is the image's (to its last partial blocks) at a quarter of the pixels.
    offset = np.float32(cv2.mean(ci)[0])
    ci -= offset
    if _mean_if_textured(ct)[1] is not None:
        return None
    scores, cy, cx = _cv_scores_peak(ci, ct)
    cdx, cdy = subpixel_offset(scores, cy, cx)
    second = _second_best_in_place(scores, cy, cx, max(1, max(th, tw) // (2 * f)))
    # Coarse window (cx, cy) averages full-res pixels from (f cx, f cy): the same upper-left corner.
    return _Coarse(int(round(f * (cx + cdx))), int(round(f * (cy + cdy))), second, scores.size, offset)


def ncc_coarse_to_fine(image: Any, template: Any, *, coarse_factor: int = 2, fine_radius_px: int = 2) -> NccMatch:
    """The rover's search (paper 2.8): NCC of the f x f down-sampled template over the whole down-sampled
    image, then full resolution only in a (2r + 1)^2 window around the up-scaled coarse best.

    image : (ih, iw); template : (th, tw), any real dtype. The fine window is re-centred (a few steps at
    most) if its best score lies on its edge, so the final peak is a true local maximum of the full-res
    map; the subpixel fit uses the full-res scores around it. `second_score` comes from the coarse map.
    """
    img = as_float32_image(image, "image")
    # the template's finite check is on the mean `_check_pair` takes anyway (one reduction fewer a call)
    tpl, _ = _float32_2d(template, "template")
    tpl = tpl - np.float32(_check_pair(img, tpl))
    f = int(coarse_factor)
    r = int(fine_radius_px)
    if f < 1 or r < 1:
        raise TrackingError(f"coarse_factor must be >= 1 and fine_radius_px >= 1, got {coarse_factor}, {fine_radius_px}")
    coarse = _coarse_pass(img, tpl, f) if f > 1 else None
    if coarse is None:
        # No usable coarse pass (factor 1, a template of under 3 coarse pixels, or texture finer than the
        # coarse pixels so the coarse template is flat): search every window at full resolution.
        full = _cv_scores(img - np.float32(cv2.mean(img)[0]), tpl)
        return _match_from_map(full, tpl.shape)
    return _fine_pass(img, tpl, coarse, r)


def _fine_pass(img: np.ndarray, tpl: np.ndarray, coarse: _Coarse, r: int) -> NccMatch:
    """Full resolution in the (2r + 1)^2 windows around the coarse best, re-centred while the best
    lies on the window's edge (at most _FINE_MAX_STEPS times)."""
    th, tw = tpl.shape
    ih, iw = img.shape
    max_u, max_v = iw - tw, ih - th  # last valid window upper-left
    u0 = min(max(coarse.u0, 0), max_u)
    v0 = min(max(coarse.v0, 0), max_v)
    n_eval = coarse.n_positions
    for _ in range(_FINE_MAX_STEPS):
        ua, ub = max(0, u0 - r), min(max_u, u0 + r)
        va, vb = max(0, v0 - r), min(max_v, v0 + r)
        fine, iy, ix = _cv_scores_peak(img[va:vb + th, ua:ub + tw] - coarse.offset, tpl)
        n_eval += fine.size
        on_edge_x = (ix == 0 and ua > 0) or (ix == fine.shape[1] - 1 and ub < max_u)
        on_edge_y = (iy == 0 and va > 0) or (iy == fine.shape[0] - 1 and vb < max_v)
        if not (on_edge_x or on_edge_y):
            break
        u0, v0 = ua + ix, va + iy
    return _match_from_map(fine, tpl.shape, offset_xy=(ua, va), second_score=coarse.second_score,
                           n_positions=n_eval, peak=(iy, ix))
