"""Procedural surface albedo for the simulated world: seeded fractal textures sampled at 3-D hit points.

Textures are periodic fractal fields with a mip pyramid, looked up with OpenCV's bilinear remap and
filtered by the pixel footprint, so a rock keeps a stable, unaliased texture from 10 m down to 1.5 m.
The ground samples a plan-view (x, y) projection; rocks use tri-planar projections in their own
rotated axes blended by the surface normal (a solid texture without stretched streaks).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import scipy.fft

_REMAP_WIDTH = 4096

# The soil's metre-scale patches (drift, dust, darker sand): on the real Spirit products in data/mer/
# (`vtt texture-stats`, each product's view and sun) the 9 x 9 px brightness spreads by 1.50 (90th over
# 10th percentile) while the band contrast at 10-30 px stays low (0.015-0.025), so the spread sits at
# larger scales: the patches keep wavelengths over SOIL_PATCH_MIN_WAVELENGTH_M only, at the weight that
# brings the rendered ratio into the real band (1.33 on both views; a full-band field keeps the ratio at
# 1.21-1.26 and raises the 10-30 px contrast with it).
SOIL_COARSE_WEIGHT = 0.8
SOIL_PATCH_MIN_WAVELENGTH_M = 2.0
_SOIL_COARSE_TEXEL_M = 0.04
# Pebbles: small clasts lying on the soil, each a low dome (height/radius PEBBLE_ASPECT) with its own
# albedo. The renderer shades them through their slopes (bump mapping), so a clast shows a sunlit face
# and a dark far side as the real ones do, not a flat dark disc. Radii follow a power law
# (N(>r) ~ r^-PEBBLE_SIZE_EXPONENT, many small ones) between PEBBLE_RADIUS_M. The density and the albedo
# spread are set from the real Spirit products in data/mer/ (`vtt texture-stats`, each product's view
# and sun): the salient 2-4 px blob count (0.048-0.050 per 1000 ground px) and the 1-3 px band contrast.
PEBBLES_PER_M2 = 400.0
PEBBLE_RADIUS_M = (0.003, 0.02)
PEBBLE_SIZE_EXPONENT = 2.0
PEBBLE_ASPECT = 0.6
PEBBLE_LOG_ALBEDO_SIGMA = 0.35
_PEBBLE_MAX_SLOPE = 2.0  # tan(63 deg): the dome's rim, where its slope would be unbounded
_PEBBLE_TEXEL_M = 0.002
_PEBBLE_SIZE_PX = 2048


def fractal_field(rng: np.random.Generator, size_px: int, exponent: float,
                  min_wavelength_px: float = 0.0) -> np.ndarray:
    """(size, size) float32 periodic field with power spectrum ~ f^-exponent, zero mean, unit std;
    wavelengths under `min_wavelength_px` rolled off (exp(-(f lambda)^2)) when it is given."""
    white = rng.standard_normal((size_px, size_px), dtype=np.float32)
    spec = scipy.fft.rfft2(white, workers=-1)
    fx = np.fft.fftfreq(size_px)[:, None]
    fy = np.fft.rfftfreq(size_px)[None, :]
    f = np.hypot(fx, fy)
    f[0, 0] = 1.0
    amp = f ** (-0.5 * exponent)
    amp[0, 0] = 0.0
    amp *= np.exp(-((f / 0.45) ** 2))  # tame the very last octave (pixel-level noise)
    if min_wavelength_px > 0.0:
        amp *= np.exp(-((f * min_wavelength_px) ** 2))
    field = scipy.fft.irfft2(spec * amp.astype(np.float32), s=(size_px, size_px), workers=-1)
    field -= field.mean()
    field /= field.std()
    return field.astype(np.float32)


@dataclass(frozen=True, eq=False)
class PebbleField:
    """Clasts on the soil as one periodic 3-channel map (4.1 m square at 2 mm) with its mip pyramid:
    log-albedo change, and the surface slope (dh/dx, dh/dy of the clast's height above the soil, site x
    and y)."""

    maps: MipTexture

    def channel(self, k: int, level: int = 0) -> np.ndarray:
        """One channel (0 log-albedo, 1 slope x, 2 slope y) of one mip level, (n, n)."""
        return self.maps.levels[level][:, :, k]

    @staticmethod
    def generate(rng: np.random.Generator, per_m2: float) -> PebbleField:
        n = _PEBBLE_SIZE_PX
        period_m = n * _PEBBLE_TEXEL_M
        log_albedo = np.zeros((n, n), dtype=np.float32)
        gx = np.zeros((n, n), dtype=np.float32)
        gy = np.zeros((n, n), dtype=np.float32)
        count = int(rng.poisson(per_m2 * period_m * period_m))
        centres = rng.uniform(0.0, n, size=(count, 2))
        r0, r1 = PEBBLE_RADIUS_M
        a = PEBBLE_SIZE_EXPONENT
        # inverse CDF of the truncated power law N(>r) ~ r^-a on [r0, r1]
        u = rng.uniform(0.0, 1.0, size=count)
        radii_m = (r0 ** -a - u * (r0 ** -a - r1 ** -a)) ** (-1.0 / a)
        albedo = rng.normal(0.0, PEBBLE_LOG_ALBEDO_SIGMA, size=count).astype(np.float32)
        radii = radii_m / _PEBBLE_TEXEL_M
        # every clast's texels at once, grouped by the side of the box around it
        x0 = np.floor(centres[:, 0] - radii - 1).astype(np.int64)
        y0 = np.floor(centres[:, 1] - radii - 1).astype(np.int64)
        side = np.ceil(2 * radii + 3).astype(np.int64)
        cells: list[tuple[np.ndarray, ...]] = []
        for w in np.unique(side):
            g = np.flatnonzero(side == w)
            oy, ox = np.mgrid[0:w, 0:w]
            xs = x0[g, None, None] + ox[None]
            ys = y0[g, None, None] + oy[None]
            dx = xs + 0.5 - centres[g, 0, None, None]
            dy = ys + 0.5 - centres[g, 1, None, None]
            r2 = (radii[g] ** 2)[:, None, None]
            d2 = dx * dx + dy * dy
            inside = d2 < r2
            root = np.sqrt(np.maximum(r2 - d2, 1e-6))
            h = PEBBLE_ASPECT * root  # texels
            sx = np.clip(-PEBBLE_ASPECT * dx / root, -_PEBBLE_MAX_SLOPE, _PEBBLE_MAX_SLOPE)
            sy = np.clip(-PEBBLE_ASPECT * dy / root, -_PEBBLE_MAX_SLOPE, _PEBBLE_MAX_SLOPE)
            la = np.broadcast_to(albedo[g, None, None], inside.shape)
            # the texture's rows are site y, its columns site x (see MipTexture.sample)
            flat = (ys % n) * n + (xs % n)
            cells.append(tuple(a[inside] for a in (flat, h, sx, sy, la)))
        flat, h, sx, sy, la = (np.concatenate([c[k] for c in cells]) for k in range(5))
        # a clast lies on top of any lower one it overlaps: each texel keeps the highest surface
        top = np.zeros(n * n, dtype=np.float64)
        np.maximum.at(top, flat, h)
        win = h >= top[flat]
        for grid, values in ((gx, sx), (gy, sy), (log_albedo, la)):
            grid.reshape(-1)[flat[win]] = values[win]
        return PebbleField(maps=MipTexture.build(np.stack([log_albedo, gx, gy], axis=2), _PEBBLE_TEXEL_M))


def _remap_points(image: np.ndarray, x_px: np.ndarray, y_px: np.ndarray) -> np.ndarray:
    """Bilinear, wrapped samples of `image` ((h, w) or (h, w, c)) at float pixel coordinates (n,), via
    cv2.remap: (n,) or (n, c)."""
    n = len(x_px)
    channels = image.shape[2:]
    if n == 0:
        return np.zeros((0, *channels), dtype=np.float32)
    # rows of at most _REMAP_WIDTH (remap's maps must stay under 32767 on a side), padded by under a row
    rows = -(-n // _REMAP_WIDTH)
    width = -(-n // rows)
    mx = np.empty(rows * width, dtype=np.float32)
    my = np.empty(rows * width, dtype=np.float32)
    mx[:n] = x_px
    my[:n] = y_px
    mx[n:] = 0.0
    my[n:] = 0.0
    out = cv2.remap(image, mx.reshape(rows, width), my.reshape(rows, width), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_WRAP)
    return out.reshape(-1, *channels)[:n]


@dataclass(frozen=True, eq=False)
class MipTexture:
    """A periodic 2-D texture with its mip pyramid.

    levels : float32 square images ((n, n) or (n, n, c): c channels sampled together), level k has
        texels of texel_m * 2**k metres
    texel_m : size of one texel of level 0 in metres
    """

    levels: tuple[np.ndarray, ...]
    texel_m: float

    @staticmethod
    def build(field: np.ndarray, texel_m: float, min_size_px: int = 4) -> MipTexture:
        levels = [np.ascontiguousarray(field, dtype=np.float32)]
        while levels[-1].shape[0] > min_size_px:
            a = levels[-1]
            levels.append(0.25 * (a[0::2, 0::2] + a[1::2, 0::2] + a[0::2, 1::2] + a[1::2, 1::2]))
        return MipTexture(levels=tuple(levels), texel_m=float(texel_m))

    @property
    def period_m(self) -> float:
        return self.levels[0].shape[0] * self.texel_m

    def sample(self, u_m: np.ndarray, v_m: np.ndarray, footprint_m: np.ndarray) -> np.ndarray:
        """Texture values (n,) (or (n, c)) float32 at surface coordinates (u, v) metres, filtered to
        footprint_m (n,).

        Picks the two mip levels around log2(footprint / texel) and blends them (trilinear mipmapping).
        """
        n_levels = len(self.levels)
        level = np.clip(np.log2(np.maximum(footprint_m, 1e-9) / self.texel_m), 0.0, n_levels - 1.0)
        lo = np.minimum(np.floor(level).astype(np.int64), n_levels - 1)
        frac = (level - lo).astype(np.float32)
        channels = self.levels[0].shape[2:]
        # channels side by side, each contiguous (rows of c values run slowly in numpy); (n, c) view at the end
        out = np.empty((*channels, len(u_m)), dtype=np.float32)
        for k in range(int(lo.min(initial=0)), int(lo.max(initial=-1)) + 1):
            at_k = np.flatnonzero(lo == k)
            if len(at_k) == 0:
                continue
            # every point at one level (a texture coarser than the pixels): views, no gathers
            sel: np.ndarray | slice = slice(None) if len(at_k) == len(lo) else at_k
            u_sel, v_sel = u_m[sel], v_m[sel]
            a = self._level_at(int(k), u_sel, v_sel)
            b = self._level_at(int(k) + 1, u_sel, v_sel) if k + 1 < n_levels else None
            f = frac[sel]
            if not channels:
                out[sel] = a if b is None else a + f * (b - a)
                continue
            for c in range(channels[0]):
                out[c][sel] = a[:, c] if b is None else a[:, c] + f * (b[:, c] - a[:, c])
        return out.T if channels else out

    def _level_at(self, k: int, u_m: np.ndarray, v_m: np.ndarray) -> np.ndarray:
        img = self.levels[k]
        w = img.shape[0]
        texel = self.texel_m * (1 << k)
        # wrapped into the period here (cv2.remap's fixed-point maps would overflow far from the origin)
        x = u_m * (1.0 / texel)
        y = v_m * (1.0 / texel)
        x -= w * np.floor(x * (1.0 / w))
        y -= w * np.floor(y * (1.0 / w))
        return _remap_points(img, x, y)


@dataclass(frozen=True, eq=False)
class SurfaceTextures:
    """The scene's textures: fine and coarse soil (plan view) and a rock texture (tri-planar)."""

    soil_fine: MipTexture
    soil_coarse: MipTexture
    rock: MipTexture
    pebbles: PebbleField | None = None

    @staticmethod
    def generate(seed: int, *, pebbles_per_m2: float = PEBBLES_PER_M2) -> SurfaceTextures:
        rng = np.random.default_rng([seed, 3])
        soil_fine = fractal_field(rng, 2048, 1.7)
        soil_coarse = fractal_field(rng, 512, 2.2, SOIL_PATCH_MIN_WAVELENGTH_M / _SOIL_COARSE_TEXEL_M)
        rock = fractal_field(rng, 1024, 1.5)
        # pits and veins on rock: thresholded second field adds sharp dark marks
        marks = fractal_field(rng, 1024, 2.0)
        rock = rock - 1.2 * np.maximum(marks - 1.3, 0.0)
        rock = ((rock - rock.mean()) / rock.std()).astype(np.float32)
        return SurfaceTextures(soil_fine=MipTexture.build(soil_fine, 0.002),
                               soil_coarse=MipTexture.build(soil_coarse, _SOIL_COARSE_TEXEL_M),
                               rock=MipTexture.build(rock, 0.0015),
                               pebbles=PebbleField.generate(rng, pebbles_per_m2))

    def soil(self, p_site_m: np.ndarray, footprint_m: np.ndarray) -> np.ndarray:
        """Soil texture (n,) at site points (n, 3): fine grain plus metre-scale patches."""
        x = p_site_m[:, 0]
        y = p_site_m[:, 1]
        fine = self.soil_fine.sample(x, y, footprint_m)
        coarse = self.soil_coarse.sample(0.7 * x - 0.71 * y + 13.1, 0.71 * x + 0.7 * y - 7.3, footprint_m)
        return 0.75 * fine + SOIL_COARSE_WEIGHT * coarse

    def pebble(self, p_site_m: np.ndarray, footprint_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The clasts at site points (n, 3): log-albedo change (n,) (0 on bare soil) and the slope (n, 2)
        of the surface they add, d(height up)/d(site x, y)."""
        n = len(p_site_m)
        if self.pebbles is None:
            return np.zeros(n, dtype=np.float32), np.zeros((n, 2), dtype=np.float32)
        u = p_site_m[:, 0] + 5.3
        v = p_site_m[:, 1] - 2.9
        m = self.pebbles.maps.sample(u, v, footprint_m)
        return m[:, 0], m[:, 1:3]

    def rock_triplanar(self, p_local_m: np.ndarray, n_local: np.ndarray, footprint_m: np.ndarray) -> np.ndarray:
        """Rock texture (n,) at points (n, 3) and unit normals (n, 3) in a rock's own rotated axes."""
        w = np.abs(n_local) ** 4
        w /= np.maximum(w.sum(axis=1, keepdims=True), 1e-12)
        out = np.zeros(len(p_local_m), dtype=np.float32)
        for axis, (a, b) in enumerate(((1, 2), (0, 2), (0, 1))):
            use = w[:, axis] > 0.02
            if not np.any(use):
                continue
            sel = np.flatnonzero(use)
            t = self.rock.sample(p_local_m[sel, a] + 0.37 * axis, p_local_m[sel, b] - 0.23 * axis, footprint_m[sel])
            out[sel] += (w[sel, axis] * t).astype(np.float32)
        return out
