"""The ICER-like coder's fast sizing (histograms as the runs of each band sorted once) gives the pixels of the
plain coder: every band quantised and histogrammed afresh at each trial step of the bisection."""

from __future__ import annotations

import numpy as np
import pytest

from tracker.sim.error_sources import _bands, _entropy_bits, _unbands, icer_like


def plain_icer(image: np.ndarray, bits_per_pixel: float, levels: int = 4, max_dn: int = 4095) -> np.ndarray:
    """The coder written out band by band: the reference the fast one is held to."""
    h, w = image.shape
    block = 2 ** levels
    ll, details = _bands(np.pad(image.astype(np.float64), ((0, -h % block), (0, -w % block)), mode="edge"), levels)

    def coded(step: float) -> tuple[float, np.ndarray, list[list[np.ndarray]]]:
        qll = np.rint(ll / step)
        qd = [[np.sign(b) * np.floor(np.abs(b) / step) for b in bands] for bands in details]
        return _entropy_bits(qll) + sum(_entropy_bits(b) for bands in qd for b in bands), qll, qd

    lo, hi = 0.05, 4096.0
    for _ in range(18):
        mid = float(np.sqrt(lo * hi))
        lo, hi = (mid, hi) if coded(mid)[0] > bits_per_pixel * image.size else (lo, mid)
    _, qll, qd = coded(hi)
    rec = [tuple(np.where(b == 0, 0.0, np.sign(b) * (np.abs(b) + 0.5) * hi) for b in bands) for bands in qd]
    return np.clip(np.rint(_unbands(qll * hi, rec)[:h, :w]), 0, max_dn).astype(np.uint16)  # type: ignore[arg-type]


def _images() -> list[np.ndarray]:
    rng = np.random.default_rng(26)
    out = []
    for _ in range(12):
        h, w = (int(v) for v in rng.integers(16, 260, size=2))
        smooth = np.cumsum(np.cumsum(rng.normal(0.0, 3.0, size=(h, w)), axis=0), axis=1)
        noisy = 2000.0 + smooth * rng.uniform(0.1, 2.0) + rng.normal(0.0, rng.uniform(1.0, 400.0), size=(h, w))
        out.append(np.clip(noisy, 0, 4095).astype(np.uint16))
    out.append(np.full((40, 40), 1234, dtype=np.uint16))  # one flat image: every detail band all zero
    return out


@pytest.mark.parametrize("bits_per_pixel", [0.3, 1.0, 2.5, 8.0])
def test_icer_like_gives_the_plain_coders_pixels(bits_per_pixel: float) -> None:
    for image in _images():
        assert np.array_equal(icer_like(image, bits_per_pixel), plain_icer(image, bits_per_pixel))


def test_icer_like_at_this_rate_does_smooth_the_image() -> None:
    image = _images()[3]
    coded = icer_like(image, 0.5)
    assert 0 < np.count_nonzero(coded != image) and np.std(coded.astype(float)) < np.std(image.astype(float))
