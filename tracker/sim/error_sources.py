"""A real rover's error sources for the simulator: PMA pointing, camera-model calibration, stereo
baseline, downlink compression and attitude, read from a scene's `errors` section with their sources.

The renderer draws what the TRUE cameras at the TRUE PMA angles see; the tracker is given the FLIGHT
camera models at the COMMANDED angles; `tracker.sim.rig.SimRig` holds both for every capture. The
`ideal` mode (no errors, flight = true) is for unit tests; the shipped scenes carry MER magnitudes.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from tracker.camera import CameraModel
from tracker.errors import SceneError
from tracker.frames import Pose
from tracker.mast import NavcamMast
from tracker.sim.provenance import ERROR_SOURCES, with_sources
from tracker.stereo import MATCHING_DISPARITY_SIGMA3_PX, PAPER_DISPARITY_SIGMA3_PX

MODES = ("realistic", "ideal")
VO_MODES = ("truth+bias", "images")
MAP_MODES = ("truth", "stereo")

_PMA_KEYS = ("encoder_resolution_mrad", "backlash_mrad", "random_sigma_mrad")
_TOP_KEYS = ("mode", "pma", "camera_model_sigma_px", "stereo_sigma_px", "baseline_sigma_m",
             "downlink_bits_per_pixel", "attitude_tilt_sigma_mrad", "visual_odometry", "autonav_map")


@dataclass(frozen=True)
class PmaPointingError:
    """How far the PMA head ends up from the commanded azimuth/elevation (each axis the same).

    encoder_resolution_mrad : the angle quantum the actuator stops on (uniform error, q / sqrt(12) rms)
    backlash_mrad : gear-train dead band: the head lags the last direction of motion by half of it
    random_sigma_mrad : the rest (compliance, mast-kinematics residual), 1 sigma per move
    """

    encoder_resolution_mrad: float = 0.0
    backlash_mrad: float = 0.0
    random_sigma_mrad: float = 0.0

    @property
    def sigma_mrad(self) -> float:
        """Total 1-sigma pointing error per axis (quantisation, backlash and random part combined)."""
        q, b, r = self.encoder_resolution_mrad, self.backlash_mrad, self.random_sigma_mrad
        return float(np.sqrt(q * q / 12.0 + 0.25 * b * b + r * r))


@dataclass(frozen=True)
class ErrorSources:
    """Magnitudes of the simulated rover's error sources (see the shipped scenes for their sources).

    pma : pointing error of the head; camera_model_sigma_px : 1-sigma error per axis of the flight
        models' absolute pointing (the mast/camera calibration residual), pixels
    stereo_sigma_px : 1-sigma per axis of the right camera's model relative to the left (disparity bias)
    baseline_sigma_m : 1-sigma error of the flight models' stereo baseline
    downlink_bits_per_pixel : ICER-like wavelet compression of downlinked images (None: lossless);
        the onboard tracker's subframes are never compressed (VTT works on the raw images in memory)
    attitude_tilt_sigma_mrad : accelerometer tilt (roll, pitch) noise of the attitude estimate
    visual_odometry, autonav_map : how those estimators work ("truth+bias"/"images", "truth"/"stereo")
    """

    mode: str = "ideal"
    pma: PmaPointingError = field(default_factory=PmaPointingError)
    camera_model_sigma_px: float = 0.0
    stereo_sigma_px: float = 0.0
    baseline_sigma_m: float = 0.0
    downlink_bits_per_pixel: float | None = None
    attitude_tilt_sigma_mrad: float | None = None
    visual_odometry: str = "truth+bias"
    autonav_map: str = "truth"

    @staticmethod
    def ideal() -> ErrorSources:
        """No error at all: the tracker's models are the true cameras (for unit tests)."""
        return ErrorSources()

    @property
    def is_ideal(self) -> bool:
        return self.mode == "ideal"

    @classmethod
    def from_mapping(cls, data: Any, source: str = "<scene>") -> ErrorSources:
        """From a scene file's `errors` mapping; `mode: ideal` ignores the magnitudes."""
        if data is None:
            return cls.ideal()
        if not isinstance(data, Mapping):
            raise SceneError(f"{source}: field errors must be a mapping, got a {type(data).__name__}")
        unknown = sorted(str(k) for k in data if k not in _TOP_KEYS)
        if unknown:
            raise SceneError(f"{source}: unknown field errors.{unknown[0]}; allowed: {', '.join(_TOP_KEYS)}")
        mode = data.get("mode", "realistic")
        if mode not in MODES:
            raise SceneError(f"{source}: field errors.mode = {mode!r}; allowed: {', '.join(MODES)}")
        vo = data.get("visual_odometry", "truth+bias")
        if vo not in VO_MODES:
            raise SceneError(f"{source}: field errors.visual_odometry = {vo!r}; allowed: {', '.join(VO_MODES)}")
        amap = data.get("autonav_map", "truth")
        if amap not in MAP_MODES:
            raise SceneError(f"{source}: field errors.autonav_map = {amap!r}; allowed: {', '.join(MAP_MODES)}")
        if mode == "ideal":
            return dataclasses.replace(cls.ideal(), visual_odometry=vo, autonav_map=amap)

        def number(d: Mapping[str, Any], key: str, prefix: str, hi: float) -> float:
            v = d.get(key, 0.0)
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or not 0.0 <= v <= hi:
                raise SceneError(f"{source}: field {prefix}{key} must be a number in [0, {hi}], got {v!r}")
            return float(v)

        pma_d = data.get("pma") or {}
        if not isinstance(pma_d, Mapping):
            raise SceneError(f"{source}: field errors.pma must be a mapping of {', '.join(_PMA_KEYS)}")
        bad = sorted(str(k) for k in pma_d if k not in _PMA_KEYS)
        if bad:
            raise SceneError(f"{source}: unknown field errors.pma.{bad[0]}; allowed: {', '.join(_PMA_KEYS)}")
        pma = PmaPointingError(**{k: number(pma_d, k, "errors.pma.", 50.0) for k in _PMA_KEYS})
        bpp = data.get("downlink_bits_per_pixel")
        if bpp is not None:
            bpp = number(data, "downlink_bits_per_pixel", "errors.", 12.0)
            if bpp < 0.05:
                raise SceneError(f"{source}: field errors.downlink_bits_per_pixel = {bpp} is below 0.05; "
                                 f"allowed 0.05..12 or null (lossless)")
        tilt = data.get("attitude_tilt_sigma_mrad")
        return cls(mode="realistic", pma=pma,
                   camera_model_sigma_px=number(data, "camera_model_sigma_px", "errors.", 20.0),
                   stereo_sigma_px=number(data, "stereo_sigma_px", "errors.", 20.0),
                   baseline_sigma_m=number(data, "baseline_sigma_m", "errors.", 0.05),
                   downlink_bits_per_pixel=bpp,
                   attitude_tilt_sigma_mrad=None if tilt is None else number(data, "attitude_tilt_sigma_mrad",
                                                                             "errors.", 50.0),
                   visual_odometry=vo, autonav_map=amap)

    def disparity_budget(self) -> dict[str, float]:
        """The 3-sigma disparity error (px) of a range from this rover's stereo pair: the right camera's
        calibration against the left (3 x `stereo_sigma_px`, the x part) and the match, which the images
        make and which is taken here at the figure the ground tool states for it (measured on target
        picks, `tracker.stereo.MATCHING_DISPARITY_SIGMA3_PX`; `vtt paper` measures it again), independent,
        in quadrature; beside the paper's 1 px for the flight system as a whole (section 2.10), which the
        shipped scenes' 0.244 px calibration completes."""
        calibration = 3.0 * self.stereo_sigma_px
        return {"disparity_3sigma_px_calibration": calibration,
                "disparity_3sigma_px_matching": MATCHING_DISPARITY_SIGMA3_PX,
                "disparity_3sigma_px_total": float(np.hypot(calibration, MATCHING_DISPARITY_SIGMA3_PX)),
                "disparity_3sigma_px_paper": PAPER_DISPARITY_SIGMA3_PX}

    def magnitudes(self) -> dict[str, float | None]:
        """Every magnitude of these error sources, keyed as `tracker.sim.provenance.ERROR_SOURCES`."""
        return {"pma_pointing_sigma_mrad": self.pma.sigma_mrad,
                **{f"pma.{k}": v for k, v in dataclasses.asdict(self.pma).items()},
                "camera_model_sigma_px": self.camera_model_sigma_px, "stereo_sigma_px": self.stereo_sigma_px,
                "baseline_sigma_m": self.baseline_sigma_m,
                "downlink_bits_per_pixel": self.downlink_bits_per_pixel,
                "attitude_tilt_sigma_mrad": self.attitude_tilt_sigma_mrad, **self.disparity_budget()}

    def to_dict(self) -> dict[str, Any]:
        """What `vtt scene --json` reports under `errors`: the values, the disparity budget, and under
        `magnitudes` each one with its source or its `estimate` mark (none in the ideal mode)."""
        return {"mode": self.mode, "pma_pointing_sigma_mrad": self.pma.sigma_mrad,
                "pma": dataclasses.asdict(self.pma),
                "camera_model_sigma_px": self.camera_model_sigma_px, "stereo_sigma_px": self.stereo_sigma_px,
                "baseline_sigma_m": self.baseline_sigma_m,
                "downlink_bits_per_pixel": self.downlink_bits_per_pixel,
                "attitude_tilt_sigma_mrad": self.attitude_tilt_sigma_mrad,
                "visual_odometry": self.visual_odometry, "autonav_map": self.autonav_map,
                **self.disparity_budget(),
                "magnitudes": {} if self.is_ideal else with_sources(self.magnitudes(), ERROR_SOURCES)}

    # ----- drawing one rover's errors -------------------------------------------------------------
    def true_mast(self, flight: NavcamMast, rng: np.random.Generator) -> NavcamMast:
        """The mast the world really has, given the flight calibration: its boresight off by the
        calibration error, the right camera off the left by the stereo error, the baseline off."""
        if self.is_ideal:
            return flight
        f = flight.focal_px
        d_abs = self.camera_model_sigma_px * rng.standard_normal(2) / f
        d_rel = self.stereo_sigma_px * rng.standard_normal(2)
        d_base = self.baseline_sigma_m * float(rng.standard_normal())
        return dataclasses.replace(
            flight,
            boresight_offset_rad=(flight.boresight_offset_rad[0] + float(d_abs[0]),
                                  flight.boresight_offset_rad[1] + float(d_abs[1])),
            right_centre_offset_px=(flight.right_centre_offset_px[0] + float(d_rel[0]),
                                    flight.right_centre_offset_px[1] + float(d_rel[1])),
            baseline_m=flight.baseline_m + d_base)

    def true_fixed_pair(self, left: CameraModel, right: CameraModel,
                        rng: np.random.Generator) -> tuple[CameraModel, CameraModel]:
        """The true cameras of a body-mounted stereo pair (the Hazcams), given its flight models: the
        magnitudes `true_mast` gives the Navcams, in the pair's own pixels. Both turned about the left
        centre by the calibration error (the bar's mounting), the right one further by the stereo error
        and moved along the baseline by the baseline error."""
        if self.is_ideal:
            return left, right
        f = float(left.hs)
        d_abs = self.camera_model_sigma_px * rng.standard_normal(2) / f
        d_rel = self.stereo_sigma_px * rng.standard_normal(2) / f
        d_base = self.baseline_sigma_m * float(rng.standard_normal())
        # a pixel shift along image x is a turn about the image's y axis, along y one about its x axis
        R_abs = _axis_angle(left.Vy, float(d_abs[0])) @ _axis_angle(left.Hx, -float(d_abs[1]))
        R_rel = _axis_angle(right.Vy, float(d_rel[0])) @ _axis_angle(right.Hx, -float(d_rel[1]))
        b = right.C - left.C
        true_l = left.transformed(_turn_about(R_abs, left.C))
        c_right = left.C + R_abs @ (b * (1.0 + d_base / float(np.linalg.norm(b))))
        moved = right.transformed(Pose(R_abs, c_right - R_abs @ right.C))
        true_r = moved.transformed(_turn_about(R_rel, moved.C))
        return true_l, true_r


def _axis_angle(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """(3, 3) rotation by angle_rad about the unit axis (Rodrigues)."""
    k = np.asarray(axis, dtype=float) / float(np.linalg.norm(axis))
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle_rad) * K + (1.0 - np.cos(angle_rad)) * (K @ K)


def _turn_about(R: np.ndarray, centre: np.ndarray) -> Pose:
    """The pose that turns space by R about `centre` (which stays put)."""
    return Pose(R, centre - R @ centre)


class PmaPointing:
    """The PMA head's state: where it truly points after each commanded move (backlash remembers the
    last direction of motion of each axis)."""

    def __init__(self, error: PmaPointingError, rng: np.random.Generator, *, ideal: bool = False) -> None:
        self.error = error
        self.ideal = ideal
        self._rng = rng
        self._last = (0.0, 0.0)
        self._dir = (1.0, 1.0)

    def move(self, az_cmd_rad: float, el_cmd_rad: float) -> tuple[float, float]:
        """True (az, el) of the head after a move to the commanded angles (radians)."""
        if self.ideal:
            return float(az_cmd_rad), float(el_cmd_rad)
        e = self.error
        out = []
        dirs = []
        for cmd, last, prev_dir in zip((az_cmd_rad, el_cmd_rad), self._last, self._dir, strict=True):
            direction = prev_dir if abs(cmd - last) < 1e-9 else float(np.sign(cmd - last))
            q = 1e-3 * e.encoder_resolution_mrad
            stop = cmd if q <= 0 else q * np.round(cmd / q)
            lag = -0.5e-3 * e.backlash_mrad * direction
            out.append(float(stop + lag + 1e-3 * e.random_sigma_mrad * self._rng.standard_normal()))
            dirs.append(direction)
        self._last = (float(az_cmd_rad), float(el_cmd_rad))
        self._dir = (dirs[0], dirs[1])
        return out[0], out[1]


# ----- ICER-like downlink compression ---------------------------------------------------------------
def _lift_53(x: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """One level of the 5/3 wavelet (JPEG 2000's reversible filter, here in floats) along an axis of
    even length, with symmetric extension: (low, high) halves."""
    x = np.moveaxis(x, axis, 0)
    even, odd = x[0::2].copy(), x[1::2].copy()
    # predict odd[i] from even[i] + even[i + 1] (the last from even[-1] twice), then update even[i]
    # from odd[i - 1] + odd[i] (the first from odd[0] twice)
    odd[:-1] -= 0.5 * (even[:-1] + even[1:])
    odd[-1] -= 0.5 * (even[-1] + even[-1])
    even[1:] += 0.25 * (odd[:-1] + odd[1:])
    even[0] += 0.25 * (odd[0] + odd[0])
    return np.moveaxis(even, 0, axis), np.moveaxis(odd, 0, axis)


def _unlift_53(even: np.ndarray, odd: np.ndarray, axis: int) -> np.ndarray:
    """Inverse of `_lift_53`."""
    even, odd = np.moveaxis(even, axis, 0).copy(), np.moveaxis(odd, axis, 0).copy()
    even[1:] -= 0.25 * (odd[:-1] + odd[1:])
    even[0] -= 0.25 * (odd[0] + odd[0])
    odd[:-1] += 0.5 * (even[:-1] + even[1:])
    odd[-1] += 0.5 * (even[-1] + even[-1])
    out = np.empty((2 * len(even),) + even.shape[1:], dtype=even.dtype)
    out[0::2], out[1::2] = even, odd
    return np.moveaxis(out, 0, axis)


def _entropy_bits(q: np.ndarray) -> float:
    """Zeroth-order entropy (bits) of the integer symbols: what an ideal entropy coder spends."""
    qi = q.astype(np.int64).ravel()
    counts = np.bincount(qi - qi.min())
    counts = counts[counts > 0]
    p = counts / counts.sum()
    return float(-(counts * np.log2(p)).sum())


def _bands(image: np.ndarray, levels: int) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray, np.ndarray]]]:
    ll = image.astype(np.float64)
    details = []
    for _ in range(levels):
        lo, hi = _lift_53(ll, 1)
        ll_, lh = _lift_53(lo, 0)
        hl, hh = _lift_53(hi, 0)
        details.append((lh, hl, hh))
        ll = ll_
    return ll, details


def _unbands(ll: np.ndarray, details: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> np.ndarray:
    for lh, hl, hh in reversed(details):
        lo = _unlift_53(ll, lh, 0)
        hi = _unlift_53(hl, hh, 0)
        ll = _unlift_53(lo, hi, 1)
    return ll


def icer_like(image: np.ndarray, bits_per_pixel: float, *, levels: int = 4, max_dn: int = 4095) -> np.ndarray:
    """The image after wavelet compression at `bits_per_pixel` (ICER-like: a 5/3 wavelet, one uniform
    dead-zone quantiser step for all bands, chosen by bisection so that the coded size (zeroth-order
    entropy of the quantised coefficients) fits the bit budget). Returns uint16 like the input.

    ICER (Kiely and Klimesh 2003) is a progressive wavelet coder; at a given rate its distortion is that
    of a quantised wavelet transform, which is what this reproduces (smoothing, ringing at edges).
    """
    img = np.asarray(image)
    if img.ndim != 2 or min(img.shape) < 2 ** levels:
        raise SceneError(f"icer_like needs a 2-D image at least {2 ** levels} px on a side, got {img.shape}")
    h, w = img.shape
    block = 2 ** levels
    padded = np.pad(img.astype(np.float64), ((0, -h % block), (0, -w % block)), mode="edge")
    ll, details = _bands(padded, levels)
    coder = _DeadZoneCoder(ll, details)
    budget = float(bits_per_pixel) * img.size
    lo, hi = 0.05, 4096.0
    for _ in range(18):  # to 2 % of the step
        mid = float(np.sqrt(lo * hi))
        if coder.bits(mid) > budget:
            lo = mid
        else:
            hi = mid
    qll, qd = coder.quantised(hi)
    # reconstruct at the middle of each dead-zone bin (the usual decoder choice)
    rec = np.where(qd == 0, 0.0, np.sign(qd) * (np.abs(qd) + 0.5) * hi)
    out = _unbands(qll * hi, coder.split(rec))[:h, :w]
    return np.clip(np.rint(out), 0, max_dn).astype(np.uint16)


class _DeadZoneCoder:
    """The wavelet bands of one image under a quantiser step: the low band rounded, the detail bands
    through a dead zone (sign * floor(|c| / step)), and their coded size, the sum of each band's
    zeroth-order entropy.

    The bisection asks for the size at 18 steps. The quantiser is monotone, so over each band's
    coefficients sorted once, a step's symbols come out in ascending order: its histogram is the
    lengths of their runs, in the order a histogram of the band lists its used symbols."""

    def __init__(self, ll: np.ndarray, details: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> None:
        self.ll = ll
        bands = [b for trio in details for b in trio]
        self.shapes = [b.shape for b in bands]
        self.sizes = np.array([b.size for b in bands], dtype=np.int64)
        flat = np.concatenate([b.ravel() for b in bands])
        self.sign, self.mag = np.sign(flat), np.abs(flat)
        ordered = np.concatenate([np.sort(b, axis=None) for b in bands])
        self.sorted_sign, self.sorted_mag = np.sign(ordered), np.abs(ordered)
        self.band_first = np.concatenate([[0], np.cumsum(self.sizes)[:-1]])
        self._q = np.empty(len(ordered))  # each step's sorted symbols, written in place
        self._new_run = np.empty(len(ordered), dtype=bool)

    def quantised(self, step: float) -> tuple[np.ndarray, np.ndarray]:
        """(low band's symbols, the detail bands' symbols as one flat array), floats holding integers."""
        return np.rint(self.ll / step), self.sign * np.floor(self.mag / step)

    def bits(self, step: float) -> float:
        """The coded size (bits) at a quantiser step: the same sums, band by band, as `_entropy_bits`."""
        q = self._q
        np.divide(self.sorted_mag, step, out=q)
        np.floor(q, out=q)
        q *= self.sorted_sign
        new_run = self._new_run
        np.not_equal(q[1:], q[:-1], out=new_run[1:])
        new_run[self.band_first] = True
        starts = np.flatnonzero(new_run)
        used = np.diff(starts, append=len(q))  # each used symbol's count, band by band
        cut = np.append(np.searchsorted(starts, self.band_first), len(starts))
        terms = used * np.log2(used / np.repeat(self.sizes, np.diff(cut)))
        return _entropy_bits(np.rint(self.ll / step)) + sum(float(-terms[a:b].sum())
                                                             for a, b in zip(cut[:-1], cut[1:], strict=True))

    def split(self, flat: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """A flat array over the detail bands back into (lh, hl, hh) per level."""
        parts = np.split(flat, np.cumsum(self.sizes)[:-1])
        bands = [p.reshape(shape) for p, shape in zip(parts, self.shapes, strict=True)]
        return [(bands[i], bands[i + 1], bands[i + 2]) for i in range(0, len(bands), 3)]


def jpeg_like(image: np.ndarray, quality: int) -> np.ndarray:
    """The 12-bit image through 8-bit JPEG at a quality (for comparison with the wavelet coder)."""
    img8 = np.clip(np.asarray(image, dtype=np.float64) / 16.0, 0, 255).astype(np.uint8)
    ok, buf = cv2.imencode(".jpg", img8, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise SceneError("OpenCV could not encode the image as JPEG")
    decoded = cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)
    if decoded is None:
        raise SceneError("OpenCV could not decode its own JPEG")
    return np.asarray(decoded, dtype=np.uint16) * 16
