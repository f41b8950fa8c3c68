"""Autonav's terrain map from stereo (the scene's `errors.autonav_map: stereo`): dense stereo of rendered
Navcam wedge pairs, triangulated through the FLIGHT models and placed with the rover's ESTIMATED pose.

The paper (sec. 4, sol 1194): "two pairs of Navcam stereo images (left and right 45 deg wedges) were
used to build a sufficiently wide terrain map". Pairs are 256 x 256 (the 1024 frame averaged 4 x 4), the
resolution MER's navigation stereo ran at (Goldberg, Maimone, Matthies 2002, "Stereo vision and rover
navigation software for planetary exploration", as recalled; Maimone et al. 2007 give 256 x 256 for the
VO pairs). Cells no stereo point falls in stay unknown (NaN, HAZARD_UNKNOWN), as in MER's GESTALT map:
heights are never invented. Each cell's height is the mean of the site z of its points.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from tracker.dense_stereo import DenseStereoParams, dense_stereo
from tracker.errors import SceneError
from tracker.frames import Pose, ypr_from_rotation
from tracker.sim.autonav import AutonavParams, HeightMap, hazards_of_heights


@dataclass(frozen=True)
class StereoMapParams:
    """How the stereo map is imaged.

    downsample : 4, 256 x 256 pairs (see the module docstring)
    wedges_az_deg : (-17.5, 17.5): two 45 deg wedges about the heading (the paper's two), overlapping by
        10 deg so that the left wedge covers the right wedge's unmatched first columns (`border_margin`)
    el_deg : -35, the wedges look down at the ground from about 1 m to 7 m ahead (the arcs' 2 m
        look-ahead plus the footprint)
    max_range_m : 6.0, farther points are left out (at 256 px a disparity of 10 px: the range error
        there, R^2 / (f B) * 1 px (3 sigma) = 0.6 m, is no use for 15 cm obstacles)
    border_margin : 1.25, a left pixel closer to the image's left edge than 1.25 times its row's
        ground disparity is left out: its partner is off the right image, and SGBM matches it to a wrong,
        smaller disparity (measured on a 256 px wedge of a flat scene: 245 of the 267 points in columns
        0-16 and a blob at columns 23-30 were 8-50 cm below the true surface, 67 of 58,000 elsewhere)
    stereo : the dense stereo tolerances; 64 disparities reach down to f B / 64 = 0.95 m at 256 px,
        with OpenCV's 5-path aggregation: on these small wedges it maps flat ground 0.5 cm high where
        the 8 paths full frames use put it 1.8 cm high (`DenseStereoParams.eight_paths`)
    """

    downsample: int = 4
    wedges_az_deg: tuple[float, ...] = (-17.5, 17.5)
    el_deg: float = -35.0
    max_range_m: float = 6.0
    border_margin: float = 1.25
    stereo: DenseStereoParams = field(default_factory=lambda: DenseStereoParams(num_disparities=64,
                                                                                   eight_paths=False))


@dataclass
class StereoHeightMapper:
    """Builds Autonav height maps from the stereo of wedge pairs rendered through a SimRig."""

    rig: Any
    params: StereoMapParams = field(default_factory=StereoMapParams)
    _captures: int = 0

    def points_rover(self, T_site_rover_true: Pose) -> np.ndarray:
        """(n, 3) stereo points of all wedges in the rover frame (flight models at the commanded angles)."""
        p = self.params
        out = []
        ifov = float(p.downsample) / float(self.rig.true_mast.focal_px)
        for az_deg in p.wedges_az_deg:
            az_cmd, el_cmd = np.radians(az_deg), np.radians(p.el_deg)
            az, el = self.rig.pointing.move(az_cmd, el_cmd)
            true_cams = self.rig.true_mast.cameras(az, el)
            flight = [c.downsampled(p.downsample) for c in self.rig.flight_mast.cameras(az_cmd, el_cmd)]
            imgs = [self.rig.renderer.render_camera(T_site_rover_true, true_cams[eye].downsampled(p.downsample),
                                                    az, el, image_index=800000 + self._captures, eye=eye,
                                                    ifov_rad=ifov) for eye in (0, 1)]
            self._captures += 1
            res = dense_stereo(imgs[0], imgs[1], flight[0], flight[1], params=p.stereo)
            ok = res.valid & (np.nan_to_num(res.range_m, nan=np.inf) <= p.max_range_m)
            ok &= ~unmatched_border(res.disparity_px, res.valid, p.border_margin)
            out.append(res.xyz_m[ok].astype(np.float64))
        return np.concatenate(out, axis=0) if out else np.zeros((0, 3))

    def build(self, T_site_rover_true: Pose, T_site_rover_est: Pose, params: AutonavParams, *,
              reach_m: float = 0.0) -> HeightMap:
        """The height map around the ESTIMATED pose (its local level frame), from stereo at the true pose.

        reach_m : the farthest the arcs go (the map covers it plus the footprint and ground window, as
        `tracker.sim.autonav.build_height_map`)
        """
        half_m = max(params.map_radius_m,
                     reach_m + 0.5 * np.hypot(params.rover_length_m, params.rover_width_m) + params.ground_window_m)
        n = int(np.ceil(half_m / params.cell_m))
        axis = params.cell_m * np.arange(-n, n + 1)
        p_site = T_site_rover_est.apply(self.points_rover(T_site_rover_true))
        if len(p_site) == 0:
            raise SceneError("Autonav stereo saw no ground: the map is empty (all wedges without stereo)")
        yaw = ypr_from_rotation(T_site_rover_est.rotation)[0]
        c, s = np.cos(yaw), np.sin(yaw)
        d = p_site[:, :2] - T_site_rover_est.translation_m[:2]
        u = c * d[:, 0] + s * d[:, 1]
        v = -s * d[:, 0] + c * d[:, 1]
        iu = np.rint(u / params.cell_m).astype(np.int64) + n
        iv = np.rint(v / params.cell_m).astype(np.int64) + n
        m = len(axis)
        inside = (iu >= 0) & (iu < m) & (iv >= 0) & (iv < m)
        flat = iu[inside] * m + iv[inside]
        count = np.bincount(flat, minlength=m * m)
        total = np.bincount(flat, weights=p_site[inside, 2], minlength=m * m)
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.where(count > 0, total / np.maximum(count, 1), np.nan).reshape(m, m)
        return hazards_of_heights(axis, z, params)


def unmatched_border(disparity_px: np.ndarray, valid: np.ndarray, margin: float) -> np.ndarray:
    """(h, w) bool: left pixels whose right-image partner, at their row's ground disparity (the median
    of the row's valid disparities right of the widest disparity), would fall off the right image."""
    h, w = disparity_px.shape
    d = np.where(valid, disparity_px, np.nan)
    right_part = d[:, min(w - 1, int(np.nanmax(d)) if np.any(valid) else 0):]
    with np.errstate(all="ignore"):
        row_d = np.nanmedian(right_part, axis=1) if right_part.size else np.full(h, np.nan)
    row_d = np.where(np.isfinite(row_d), row_d, np.nanmax(d) if np.any(valid) else 0.0)
    cols = np.arange(w)[None, :]
    return cols < margin * row_d[:, None]


def stereo_autonav_params(params: AutonavParams | None) -> AutonavParams:
    """The path selection's tolerances for a stereo map: arcs may cross unknown cells (a stereo map has
    holes behind every rock and below the wedges), hazards must be seen."""
    return replace(params or AutonavParams(), unknown_is_hazard=False, height_noise_m=0.0)
