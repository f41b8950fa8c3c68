"""Ray-cast Navcam images of a simulated scene with Embree (embreex), as the rover sees them.

One ray per pixel from the CAHVOR models, Lambertian shading with cast shadows (terrain, rocks and the
rover's own body and mast at its true pose), sky ambient, solid procedural albedo, auto exposure,
shot + read noise and 12-bit quantisation. Deterministic: same inputs give bit-identical images.
"""

from __future__ import annotations

import copy
import dataclasses
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tracker.camera import CameraModel
from tracker.daylight import OPTICAL_DEPTH, SKYLIGHT_TO_BEAM, diffuse_irradiance, skylight_to_beam
from tracker.detector import NAVCAM_GAIN_E_PER_DN, NAVCAM_MAX_DN, NAVCAM_READ_NOISE_E
from tracker.errors import TrackingError
from tracker.frames import Pose
from tracker.mast import NavcamMast
from tracker.sim.camera_rays import CameraRayCache
from tracker.sim.embree_mesh import EmbreeMesh, PosedRoverBody, RoverBodyMeshes, require_embree
from tracker.sim.scene import (
    OBJECT_FIRST_ROCK,
    OBJECT_ROVER,
    OBJECT_SKY,
    OBJECT_TARGET,
    OBJECT_TERRAIN,
    Scene,
    Soil,
    Sun,
    scene_rover,
)
from tracker.sim.texture import SurfaceTextures
from tracker.sim.triangle_mesh import TriangleMesh
from tracker.subframe import subframe_origin

ProgressFn = Callable[[int, int], None]
Subframe = tuple[tuple[float, float], tuple[float, float], int]

_CHUNK_PX = 65536
_TILE_PX = 128
_SHADOW_EPS_M = 1e-3
EYES = ("LEFT", "RIGHT")


# diffuse skylight on the ground (tracker/daylight.py: Appelbaum and Flood 1990)
SKY_AMBIENT = SKYLIGHT_TO_BEAM
# The sky's own radiance, in the same units, under the default sky: that of a uniform sky which puts the
# skylight on level ground (a Lambertian sky of radiance L gives pi L; these units drop the pi), scaled
# with the scene's skylight. Checked on the real sol-1900 Spirit product in data/mer/ (rows 0-150 of the
# sky, median 1719 DN, against rows 320-1024 of the ground, 729 DN: 2.36; sun 60 deg up, 25 deg off the
# view's azimuth, tau 0.82), with the default scene rendered in that view, sun and sky
# (`python tests/sim/bench_light.py` prints both). Before the skylight followed the sol's optical
# depth, a hand-set 0.68 at tau 0.5 stood in for it. The real sky brightens toward the sun and the
# horizon; this one is flat.
SKY_RADIANCE = SKYLIGHT_TO_BEAM
# The rock texture's log-albedo scale (the soil's is its scene's `soil.texture_contrast`): an estimate
# (`tracker.sim.provenance`), at which the rendered rocks' template NCC under roll and magnification lies
# in the real rocks' bands (`vtt texture-stats`).
ROCK_TEXTURE_CONTRAST = 0.45


@dataclass(frozen=True)
class SensorModel:
    """Navcam detector and exposure model (radiance units: sunlit albedo 1 at normal incidence = 1).

    target_dn, percentile : auto exposure scales the image so that `percentile` of all its pixels (sky
        and rover deck included) lands at `target_dn`. Both real Spirit labels in data/mer/ command
        AUTO_EXPOSURE_DATA_CUT = 2000, AUTO_EXPOSURE_PERCENT = 5 (the brightest 5 %) and
        AUTO_EXPOSURE_PIXEL_FRACTION = 1.0 (the whole frame); their 95th percentiles came out at 1689
        and 1822 DN.
    gain_e_per_dn, read_noise_e : shot noise from the electron count, plus read noise
    max_dn : 12-bit ceiling; sky_radiance : flat radiance of sky pixels; ambient : sky light on the ground
        (both for the default sky, `tracker.daylight.OPTICAL_DEPTH`; the renderer scales them to the scene's)
    rover_albedo : flat albedo of the rover's own body where the cameras see it
    dn_per_radiance_per_ms : converts the exposure scale into an exposure time for the labels
    """

    target_dn: float = 2000.0
    percentile: float = 95.0
    gain_e_per_dn: float = NAVCAM_GAIN_E_PER_DN
    read_noise_e: float = NAVCAM_READ_NOISE_E
    max_dn: int = NAVCAM_MAX_DN
    sky_radiance: float = SKY_RADIANCE
    ambient: float = SKY_AMBIENT
    rover_albedo: float = 0.35
    dn_per_radiance_per_ms: float = 100.0


@dataclass(frozen=True, eq=False)
class RenderTruth:
    """What the simulator knows about each pixel of a rendered image.

    object_id : (h, w) int32, OBJECT_SKY, OBJECT_ROVER, OBJECT_TERRAIN, OBJECT_TARGET, or
        OBJECT_FIRST_ROCK + index into `scene.rocks`
    range_m : (h, w) float32, distance along the ray from its origin, C or a CAHVORE's entrance pupil (NaN for sky)
    in_shadow : (h, w) bool, surface facing away from the sun or with the sun hidden (cast shadow)
    target_xy_px : (2,) true projection of the target centre into this image's pixels, or None when it
        is behind the camera; target_range_m its range along A
    camera : the TRUE camera that took these pixels (rover frame, subframe-adjusted): `range_m` is along
        its rays. It differs from the image's `camera` (the flight model) when a rig adds calibration and
        pointing errors; None where the truth was built without one (the image's camera is then true)
    """

    object_id: np.ndarray
    range_m: np.ndarray
    in_shadow: np.ndarray
    target_xy_px: np.ndarray | None
    target_range_m: float | None
    camera: CameraModel | None = None

    @property
    def target_mask(self) -> np.ndarray:
        """(h, w) bool: pixels that see the target rock."""
        return self.object_id == OBJECT_TARGET

    @property
    def sky_mask(self) -> np.ndarray:
        return self.object_id == OBJECT_SKY


@dataclass(frozen=True, eq=False)
class RenderedImage:
    """One simulated Navcam image.

    image : (h, w) uint16, 12-bit DN
    camera : CAHVOR model of these pixels (rover frame, subframe-adjusted)
    full_camera : the same camera's full-frame (1024 x 1024 detector) model, as PDS labels carry it
    first_pixel_xy : (x0, y0) full-frame pixel of image[0, 0] (0-based)
    az_rad, el_rad : PMA angles; exposure : DN per unit radiance chosen by auto exposure
    exposure_ms : the matching exposure time; eye : "LEFT" or "RIGHT"; image_index : noise seed index
    T_site_rover_true : the true rover pose the image was rendered at
    sun_az_el_deg : (azimuth, elevation) of the sun in the site frame
    truth : per-pixel simulator truth
    scene_name, scene_seed, local_solar_time_h : where and when it was rendered
    sky_optical_depth : the dust's optical depth of the sky it was lit by
    site_latitude_deg, solar_longitude_deg : the site's latitude and the season of its sun (None when the
        scene placed the sun by azimuth and elevation)
    auto_exposure_dn : the DN the auto exposure put its percentile at
    instrument : "NAVCAM" or "FRONT_HAZCAM" (the label's INSTRUMENT_ID is it and the eye); instrument_host_id :
        the rover its camera models are measured on ("MER2" Spirit, "MER1" Opportunity)
    """

    image: np.ndarray
    camera: CameraModel
    full_camera: CameraModel
    first_pixel_xy: tuple[int, int]
    az_rad: float
    el_rad: float
    exposure: float
    exposure_ms: float
    eye: str
    image_index: int
    T_site_rover_true: Pose
    sun_az_el_deg: tuple[float, float]
    truth: RenderTruth = field(repr=False)
    scene_name: str = ""
    scene_seed: int = 0
    local_solar_time_h: float | None = None
    sky_optical_depth: float = OPTICAL_DEPTH
    site_latitude_deg: float | None = None
    solar_longitude_deg: float | None = None
    auto_exposure_dn: float = 2000.0
    instrument: str = "NAVCAM"
    instrument_host_id: str = "MER2"

    @property
    def is_subframe(self) -> bool:
        return self.image.shape != (self.full_camera.height_px, self.full_camera.width_px)


@dataclass(frozen=True)
class FixedCameraShot:
    """One exposure through a rover-frame camera that does not move with the PMA (a body-mounted Hazcam).
    camera : the TRUE one; eye_name : "LEFT" or "RIGHT"; eye : the noise draw (0, 1 Navcams, 2 others);
    (az_rad, el_rad) place the mast for the rover's own body and shadow; ifov_rad : the pixel angle the
    texture is filtered over (default the Navcam's)."""

    camera: CameraModel
    eye_name: str
    eye: int
    az_rad: float = 0.0
    el_rad: float = 0.0
    image_index: int = 0
    ifov_rad: float | None = None


@dataclass(frozen=True)
class _ImageGeometry:
    """Where a rendered image was taken: its (sub)frame camera and full camera, the subframe's first pixel,
    the PMA angles (rad), the eye's name, the image index and the rover's true pose."""

    camera: CameraModel
    full_camera: CameraModel
    first_pixel_xy: tuple[int, int]
    az_rad: float
    el_rad: float
    eye_name: str
    image_index: int
    T_site_rover_true: Pose


@dataclass
class _RayShading:
    """One chunk's per-ray outputs, filled in place: object id, range (m), in shadow, radiance."""

    ids: np.ndarray
    rng_m: np.ndarray
    shadow: np.ndarray
    radiance: np.ndarray

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(radiance, ids, range_m, shadow), the order `_shade_rays` returns."""
        return self.radiance, self.ids, self.rng_m, self.shadow


@dataclass(frozen=True)
class _RoverHits:
    """The rays `r` of a chunk that end on the rover's own body: triangle, range (m), rover-frame direction."""

    r: np.ndarray
    tri: np.ndarray
    t_m: np.ndarray
    d_rover: np.ndarray


@dataclass(frozen=True)
class _WorldHits:
    """The rays `k` of a chunk that end on terrain or a rock: range (m), site-frame direction and point,
    object id, triangle and barycentric uv, the sign that turns normals to the camera, the facing normal."""

    k: np.ndarray
    t_m: np.ndarray
    d_site: np.ndarray
    p_site: np.ndarray
    obj: np.ndarray
    tri: np.ndarray
    uv: np.ndarray
    sign: np.ndarray
    n_geo: np.ndarray


@dataclass(frozen=True)
class _WorldLight:
    """Sun light on the world hits: lit (not in any cast shadow), shadowed by the rover alone, sun direction."""

    lit: np.ndarray
    rover_shade: np.ndarray
    sun_site: np.ndarray


class Renderer:
    """Renders stereo Navcam pairs of one scene; build once, render many (the BVH is reused).

    mast : the PMA/Navcam geometry (default: the flight mast of the scene's `rover:`, `scene_rover`); sensor : detector and exposure model;
    textured : False renders every surface with its flat mean albedo (for tests and debugging).
    """

    def __init__(self, scene: Scene, *, mast: NavcamMast | None = None, sensor: SensorModel | None = None,
                 textured: bool = True) -> None:
        require_embree()
        self.scene = scene
        self.textured = bool(textured)
        self.instrument_host_id, scene_mast = scene_rover(scene)
        self.mast = mast if mast is not None else scene_mast
        self.sensor = sensor if sensor is not None else SensorModel()
        self._world = EmbreeMesh(scene.mesh)
        self._face_object = np.asarray(scene.face_object_id, dtype=np.int32)
        self._albedo = scene.object_albedo().astype(np.float32)
        self._textures = SurfaceTextures.generate(scene.seed)
        # per-object offsets into the rock texture, so neighbouring rocks do not share a pattern
        rng = np.random.default_rng([scene.seed, 4])
        n_obj = OBJECT_FIRST_ROCK + len(scene.rocks)
        self._obj_offset = rng.uniform(0.0, self._textures.rock.period_m, size=(n_obj, 3))
        self._head_rays: list[np.ndarray | None] = [None, None]
        self._tiles_done: list[np.ndarray | None] = [None, None]
        self._full_models = self.mast.cameras(0.0, 0.0)
        self._rover_cache: tuple[tuple[float, float], PosedRoverBody] | None = None
        self._rover_static: TriangleMesh | None = None
        self._rover_meshes: RoverBodyMeshes | None = None
        # rays of the other cameras (Pancam, the VO pair, Autonav's wedges), kept across their pointings
        self._camera_rays = CameraRayCache()
        #: primary rays traced so far (every image's pixels): what a benchmark's Embree floor is scaled by
        self.rays_cast = 0

    def with_mast(self, mast: NavcamMast) -> Renderer:
        """The same world (BVH, textures, sun) seen through another mast: a cheap copy whose ray caches
        start empty (they depend on the cameras)."""
        if mast == self.mast:
            return self
        other = copy.copy(self)
        other.mast = mast
        other._head_rays = [None, None]
        other._tiles_done = [None, None]
        other._full_models = mast.cameras(0.0, 0.0)
        other._rover_cache = None
        other._rover_static = None
        other._rover_meshes = None
        other.rays_cast = 0
        return other

    def set_local_solar_time(self, local_solar_time_h: float) -> None:
        """Move the sun to another local true solar time (the time of day passing during a sol); the
        geometry, textures and ray-tracing structures stay."""
        self.scene = self.scene.with_local_solar_time(local_solar_time_h)

    def set_sun(self, sun: Sun) -> None:
        """Put the sun at another azimuth and elevation (`tracker.sim.scene.Sun`); the geometry, textures
        and ray-tracing structures stay."""
        self.scene = dataclasses.replace(self.scene, sun=sun)

    # ----- geometry helpers -------------------------------------------------------------------
    def _rays_window(self, eye: int, x0: int, y0: int, w: int, h: int) -> np.ndarray:
        """(h*w, 3) float32 unit rays of a window of full-frame pixels, head frame (az = el = 0), row-major.

        Unprojected once per 128 x 128 tile on first use and kept: the rays rotate rigidly with the PMA.
        """
        cam = self._full_models[eye]
        if self._head_rays[eye] is None:
            self._head_rays[eye] = np.zeros((cam.height_px, cam.width_px, 3), dtype=np.float32)
            self._tiles_done[eye] = np.zeros((-(-cam.height_px // _TILE_PX), -(-cam.width_px // _TILE_PX)), bool)
        rays = self._head_rays[eye]
        done = self._tiles_done[eye]
        assert rays is not None and done is not None
        for ty in range(y0 // _TILE_PX, (y0 + h - 1) // _TILE_PX + 1):
            for tx in range(x0 // _TILE_PX, (x0 + w - 1) // _TILE_PX + 1):
                if done[ty, tx]:
                    continue
                ys = np.arange(ty * _TILE_PX, min((ty + 1) * _TILE_PX, cam.height_px), dtype=float)
                xs = np.arange(tx * _TILE_PX, min((tx + 1) * _TILE_PX, cam.width_px), dtype=float)
                gx, gy = np.meshgrid(xs, ys)
                tile = cam.unproject(np.stack([gx.ravel(), gy.ravel()], axis=1))
                rays[int(ys[0]):int(ys[-1]) + 1, int(xs[0]):int(xs[-1]) + 1] = tile.reshape(len(ys), len(xs), 3)
                done[ty, tx] = True
        return rays[y0:y0 + h, x0:x0 + w].reshape(-1, 3)

    def _rays_head(self, eye: int) -> np.ndarray:
        """(h*w, 3) float32 unit rays of every full-frame pixel, head frame (az = el = 0), row-major."""
        cam = self._full_models[eye]
        return self._rays_window(eye, 0, 0, cam.width_px, cam.height_px)

    def _rover_mesh(self, az_rad: float, el_rad: float) -> PosedRoverBody:
        key = (float(az_rad), float(el_rad))
        if self._rover_cache is None or self._rover_cache[0] != key:
            if self._rover_meshes is None:
                if self._rover_static is None:
                    self._rover_static = self.scene.body.mesh_static(self.mast)
                self._rover_meshes = RoverBodyMeshes(self._rover_static, self.scene.body.head_box_head_frame(self.mast),
                                                     self.mast.pivot_rover_m())
            self._rover_cache = (key, self._rover_meshes.at(self.mast.head_rotation(az_rad, el_rad)))
        return self._rover_cache[1]

    def first_hit_site(self, T_site_rover: Pose, p_rover_m: np.ndarray, dir_rover: np.ndarray) -> np.ndarray | None:
        """Where a ray (rover frame origin and direction) first meets the terrain or a rock (site frame)."""
        o = T_site_rover.apply(np.asarray(p_rover_m, dtype=float)).reshape(1, 3)
        d = T_site_rover.apply_vector(np.asarray(dir_rover, dtype=float)).reshape(1, 3)
        d = d / np.linalg.norm(d)
        tri, t, _ = self._world.first_hits(o, d)
        if tri[0] < 0:
            return None
        return (o + t[:, None] * d)[0]

    def rover_body_range_m(self, az_rad: float, el_rad: float, p_rover_m: np.ndarray,
                           dir_rover: np.ndarray) -> float:
        """How far along a ray (rover frame origin and direction) the rover's own body lies (deck, mast,
        wheels, with the head at az/el), inf when the ray misses it: the cameras' view of a target
        beside the rover ends on the deck."""
        c = np.asarray(p_rover_m, dtype=float).reshape(3)
        d = np.asarray(dir_rover, dtype=float).reshape(1, 3)
        d = d / np.linalg.norm(d)
        if not len(_rays_hit_box(c, d, *self._rover_body_box())):
            return float("inf")
        tri, t, _ = self._rover_mesh(az_rad, el_rad).first_hits(c.reshape(1, 3), d)
        return float(t[0]) if tri[0] >= 0 else float("inf")

    # ----- rendering --------------------------------------------------------------------------
    def render_pair(self, T_site_rover_true: Pose, az_rad: float, el_rad: float, *,
                    subframe: Subframe | None = None, image_index: int = 0,
                    progress: ProgressFn | None = None) -> tuple[RenderedImage, RenderedImage]:
        """Left and right images for the rover at its TRUE pose with the PMA at (az, el).

        subframe : None for full 1024 x 1024 frames, or ((xl, yl), (xr, yr), size_px): the full-frame
            centre pixels of the left and right subframes and their side (see `subframe_origin`)
        image_index : selects the sensor-noise draw (with the scene seed)
        progress : called as progress(done, total) in pixel chunks (for a terminal progress bar)
        """
        windows = self._windows(subframe)
        total = sum(self._n_chunks(w) for w in windows)
        counter = [0]

        def tick() -> None:
            counter[0] += 1
            if progress is not None:
                progress(counter[0], total)

        out = [self._render_eye(T_site_rover_true, az_rad, el_rad, eye, windows[eye], image_index, tick)
               for eye in (0, 1)]
        return out[0], out[1]

    def render_truth(self, T_site_rover_true: Pose, az_rad: float, el_rad: float, *,
                     subframe: Subframe | None = None) -> tuple[RenderTruth, RenderTruth]:
        """Per-pixel truth (object ids, ranges, shadows, target centre) without texture or noise."""
        windows = self._windows(subframe)
        res = []
        for eye in (0, 1):
            x0, y0, w, h = windows[eye]
            cam = self._camera(az_rad, el_rad, eye)
            radiance, ids, rng_m, shadow = self._trace(T_site_rover_true, az_rad, el_rad, eye, windows[eye],
                                                       shade=False, tick=None)
            res.append(self._truth(T_site_rover_true, cam.subframe(x0, y0, w, h), ids, rng_m, shadow))
        return res[0], res[1]

    def render_camera(self, T_site_rover_true: Pose, camera: CameraModel, az_rad: float, el_rad: float, *,
                      image_index: int = 0, eye: int = 2, ifov_rad: float | None = None) -> np.ndarray:
        """A (h, w) uint16 image through any rover-frame camera on the PMA head (the Pancam), with the
        same shading, shadows, auto exposure and noise as the Navcams; (az, el) place the rover's mast.
        ifov_rad : the pixel angle the texture is filtered over (default the Navcam's; a downsampled
        Navcam's pixel covers several full-frame pixels); eye : the noise draw (0, 1 Navcams, 2 others)"""
        radiance, _, _, _ = self._trace_camera(T_site_rover_true, camera, az_rad, el_rad, ifov_rad=ifov_rad)
        image, _ = self._expose(radiance, image_index, int(eye))
        return image

    def render_fixed_camera(self, T_site_rover_true: Pose, shot: FixedCameraShot, *,
                            tick: Callable[[], None] | None = None) -> RenderedImage:
        """A full `RenderedImage` (pixels and per-pixel truth) through a rover-frame camera that does not
        move with the PMA (a body-mounted Hazcam), as `shot` says."""
        camera = shot.camera
        radiance, ids, rng_m, shadow = self._trace_camera(T_site_rover_true, camera, shot.az_rad, shot.el_rad,
                                                          ifov_rad=shot.ifov_rad, tick=tick)
        image, k = self._expose(radiance, shot.image_index, int(shot.eye))
        geometry = _ImageGeometry(camera=camera, full_camera=camera, first_pixel_xy=(0, 0), az_rad=shot.az_rad,
                                  el_rad=shot.el_rad, eye_name=shot.eye_name, image_index=shot.image_index,
                                  T_site_rover_true=T_site_rover_true)
        return self._rendered_image(image, k, geometry,
                                    self._truth(T_site_rover_true, camera, ids, rng_m, shadow))

    def _rendered_image(self, image: np.ndarray, exposure: float, geometry: _ImageGeometry,
                        truth: RenderTruth) -> RenderedImage:
        """The `RenderedImage` of exposed pixels, with the scene's sun, sky and auto-exposure settings."""
        sun = self.scene.sun
        g = geometry
        return RenderedImage(
            image=image, camera=g.camera, full_camera=g.full_camera, first_pixel_xy=g.first_pixel_xy,
            az_rad=float(g.az_rad), el_rad=float(g.el_rad), exposure=exposure,
            exposure_ms=exposure / self.sensor.dn_per_radiance_per_ms, eye=g.eye_name,
            image_index=int(g.image_index), T_site_rover_true=g.T_site_rover_true,
            sun_az_el_deg=(sun.azimuth_deg, sun.elevation_deg), truth=truth, scene_name=self.scene.name,
            scene_seed=self.scene.seed, local_solar_time_h=sun.local_solar_time_h,
            sky_optical_depth=float(sun.optical_depth), site_latitude_deg=sun.latitude_deg,
            solar_longitude_deg=sun.solar_longitude_deg, auto_exposure_dn=self.sensor.target_dn,
            instrument_host_id=self.instrument_host_id)

    @staticmethod
    def camera_chunks(camera: CameraModel) -> int:
        """How many times `render_fixed_camera` calls its tick for this camera (rows of pixel chunks)."""
        rows_per_chunk = max(1, _CHUNK_PX // int(camera.width_px))
        return -(-int(camera.height_px) // rows_per_chunk)

    def _trace_camera(self, T: Pose, camera: CameraModel, az_rad: float, el_rad: float, *,
                      ifov_rad: float | None, tick: Callable[[], None] | None = None,
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Radiance, object ids, range (from each ray's own origin) and shadow, (h, w) each, of every pixel
        of a rover-frame camera. A CAHVORE pixel's ray starts at its own entrance pupil, which moves along
        O with the off-axis angle (0.8 mm at 60 deg for the Opportunity front Hazcam), not at C."""
        h, w = int(camera.height_px), int(camera.width_px)
        rover = self._rover_mesh(az_rad, el_rad)
        n = h * w
        radiance = np.empty(n, dtype=np.float32)
        ids = np.empty(n, dtype=np.int32)
        rng_m = np.empty(n, dtype=np.float32)
        shadow = np.empty(n, dtype=bool)
        origins, dirs = self._camera_rays.rays(camera)
        rows_per_chunk = max(1, _CHUNK_PX // w)
        for y0 in range(0, h, rows_per_chunk):
            sl = slice(y0 * w, min(h, y0 + rows_per_chunk) * w)
            c_rover = origins if origins.ndim == 1 else origins[sl]
            radiance[sl], ids[sl], rng_m[sl], shadow[sl] = self._shade_rays(T, c_rover, dirs[sl], rover, True,
                                                                            ifov_rad=ifov_rad)
            if tick is not None:
                tick()
        return radiance.reshape(h, w), ids.reshape(h, w), rng_m.reshape(h, w), shadow.reshape(h, w)

    def _windows(self, subframe: Subframe | None) -> list[tuple[int, int, int, int]]:
        full = self._full_models[0]
        if subframe is None:
            return [(0, 0, full.width_px, full.height_px)] * 2
        try:
            (xl, yl), (xr, yr), size = subframe
        except (TypeError, ValueError) as err:
            raise TrackingError(f"subframe must be ((xl, yl), (xr, yr), size_px), got {subframe!r}") from err
        wins = []
        for c in ((xl, yl), (xr, yr)):
            x0, y0 = subframe_origin(c, int(size), full.width_px, full.height_px)
            wins.append((x0, y0, int(size), int(size)))
        return wins

    @staticmethod
    def _n_chunks(window: tuple[int, int, int, int]) -> int:
        return max(1, -(-window[2] * window[3] // _CHUNK_PX))

    def _camera(self, az_rad: float, el_rad: float, eye: int) -> CameraModel:
        return self.mast.cameras(az_rad, el_rad)[eye]

    def _render_eye(self, T: Pose, az: float, el: float, eye: int, window: tuple[int, int, int, int],
                    image_index: int, tick: Callable[[], None]) -> RenderedImage:
        x0, y0, w, h = window
        full_cam = self._camera(az, el, eye)
        cam = full_cam.subframe(x0, y0, w, h)
        radiance, ids, rng_m, shadow = self._trace(T, az, el, eye, window, shade=True, tick=tick)
        image, k = self._expose(radiance, image_index, eye)
        geometry = _ImageGeometry(camera=cam, full_camera=full_cam, first_pixel_xy=(x0, y0), az_rad=az, el_rad=el,
                                  eye_name=EYES[eye], image_index=image_index, T_site_rover_true=T)
        return self._rendered_image(image, k, geometry, self._truth(T, cam, ids, rng_m, shadow))

    def _truth(self, T: Pose, cam: CameraModel, ids: np.ndarray, rng_m: np.ndarray, shadow: np.ndarray) -> RenderTruth:
        p_rover = T.inverse().apply(self.scene.target.p_site_m)
        xy, rng = cam.project(p_rover[None, :], allow_behind=True)
        if np.all(np.isfinite(xy[0])):
            txy: np.ndarray | None = xy[0]
            trange: float | None = float(rng[0])
        else:
            txy, trange = None, None
        return RenderTruth(object_id=ids, range_m=rng_m, in_shadow=shadow, target_xy_px=txy, target_range_m=trange,
                           camera=cam)

    def _trace(self, T: Pose, az: float, el: float, eye: int, window: tuple[int, int, int, int], *,
               shade: bool, tick: Callable[[], None] | None,
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Radiance (h, w) float32, object ids (h, w) int32, range (h, w) float32, shadow (h, w) bool."""
        x0, y0, w, h = window
        rays_head = self._rays_window(eye, x0, y0, w, h)
        R_head = self.mast.head_rotation(az, el)
        c_rover = self.mast.camera_centres(az, el)[eye]
        rover = self._rover_mesh(az, el)
        n = w * h
        radiance = np.empty(n, dtype=np.float32)
        ids = np.empty(n, dtype=np.int32)
        rng_m = np.empty(n, dtype=np.float32)
        shadow = np.empty(n, dtype=bool)
        for i in range(0, n, _CHUNK_PX):
            sl = slice(i, min(n, i + _CHUNK_PX))
            d_rover = _rotate(rays_head[sl], R_head)
            radiance[sl], ids[sl], rng_m[sl], shadow[sl] = self._shade_rays(T, c_rover, d_rover, rover, shade)
            if tick is not None:
                tick()
        return radiance.reshape(h, w), ids.reshape(h, w), rng_m.reshape(h, w), shadow.reshape(h, w)

    def _shade_rays(self, T: Pose, c_rover: np.ndarray, d_rover: np.ndarray, rover: PosedRoverBody, shade: bool,
                    *, ifov_rad: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """c_rover : (3,) one camera centre, or (n, 3) each ray's own origin (a CAHVORE's moving pupil)."""
        n = len(d_rover)
        self.rays_cast += n
        c_all = np.broadcast_to(np.asarray(c_rover, dtype=float), (n, 3))
        o_site = T.apply(c_all) if np.ndim(c_rover) == 2 else np.broadcast_to(T.apply(c_rover), (n, 3))
        d_site = _rotate(d_rover, T.rotation)
        tri, t, uv = self._world.first_hits(o_site, d_site)
        tri_r, t_r = self._rover_first_hits(c_all, d_rover, rover)
        out = _RayShading(ids=np.full(n, OBJECT_SKY, dtype=np.int32), rng_m=np.full(n, np.nan, dtype=np.float32),
                          shadow=np.zeros(n, dtype=bool),
                          radiance=np.full(n, self.sensor.sky_radiance * self._sky_scale(), dtype=np.float32))
        on_rover = (tri_r >= 0) & (t_r < t)
        on_world = (tri >= 0) & ~on_rover
        sun_site = self.scene.sun.direction_site()
        if np.any(on_rover):
            r = np.flatnonzero(on_rover)
            self._shade_rover_body(_RoverHits(r=r, tri=tri_r[r], t_m=t_r[r], d_rover=_rows(d_rover, r)), T, rover,
                                   sun_site, out)
        if not np.any(on_world):
            return out.arrays()
        hits = self._world_hits(np.flatnonzero(on_world), o_site, d_site, (tri, t, uv))
        out.ids[hits.k] = hits.obj
        out.rng_m[hits.k] = hits.t_m
        lit, rover_shade = self._sun_lit(hits, T, rover, sun_site)
        out.shadow[hits.k] = ~lit
        if shade:
            self._shade_world(hits, _WorldLight(lit=lit, rover_shade=rover_shade, sun_site=sun_site), ifov_rad, out)
        return out.arrays()

    def _rover_first_hits(self, c_all: np.ndarray, d_rover: np.ndarray,
                          rover: PosedRoverBody) -> tuple[np.ndarray, np.ndarray]:
        """Each ray's first triangle of the rover's own body (-1 where none) and its range (inf where none)."""
        n = len(d_rover)
        tri_r = np.full(n, -1, dtype=np.int64)
        t_r = np.full(n, np.inf)
        # only rays that enter the body's box can see the rover (the camera bar is behind the cameras)
        cand = _rays_hit_box(c_all, d_rover, *self._rover_body_box())
        if len(cand):
            tri_r[cand], t_r[cand], _ = rover.first_hits(np.ascontiguousarray(_rows(c_all, cand)),
                                                             _rows(d_rover, cand))
        return tri_r, t_r

    def _shade_rover_body(self, hits: _RoverHits, T: Pose, rover: PosedRoverBody, sun_site: np.ndarray,
                          out: _RayShading) -> None:
        """The rover's own body, where the cameras see it: flat albedo, no cast shadows."""
        r = hits.r
        out.ids[r] = OBJECT_ROVER
        out.rng_m[r] = hits.t_m
        nr = _rows(rover.face_normals, hits.tri)
        nr = np.where((np.einsum("ij,ij->i", nr, hits.d_rover) > 0)[:, None], -nr, nr)
        sun_rover = T.rotation.T @ sun_site
        cos_i = np.maximum(_dot(nr, sun_rover), 0.0)
        out.shadow[r] = cos_i <= 0
        out.radiance[r] = self.sensor.rover_albedo * (cos_i + self.sensor.ambient * self._sky_scale())

    def _world_hits(self, k: np.ndarray, o_site: np.ndarray, d_site: np.ndarray,
                    first: tuple[np.ndarray, np.ndarray, np.ndarray]) -> _WorldHits:
        """The rays `k` that end on terrain or a rock; first : (triangle, range, barycentric uv) of every ray."""
        tri, t, uv = first
        rays: np.ndarray | slice = slice(None) if len(k) == len(t) else k  # every ray hit: views, no gathers
        tk = t[rays]
        dk = _rows(d_site, rays)
        # one camera centre for all rays: the same sums, without gathering the broadcast origins
        p = (o_site[:1] if o_site.strides[0] == 0 else _rows(o_site, rays)) + tk[:, None] * dk
        tri_k = tri[rays]
        obj = self._face_object[tri_k]
        n_geo = _rows(self._world.face_normals, tri_k)
        sign = np.where(np.einsum("ij,ij->i", n_geo, dk) > 0, -1.0, 1.0)[:, None]  # face the camera
        return _WorldHits(k=k, t_m=tk, d_site=dk, p_site=p, obj=obj, tri=tri_k, uv=_rows(uv, rays), sign=sign,
                          n_geo=n_geo * sign)

    def _sun_lit(self, hits: _WorldHits, T: Pose, rover: PosedRoverBody,
                 sun_site: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cast shadows: terrain and rocks, then the rover's body and mast at its true pose. Returns (lit, shadowed
        by the rover alone), the latter because baked worlds need it apart."""
        p, n_geo = hits.p_site, hits.n_geo
        facing = _dot(n_geo, sun_site) > 0
        lit = facing.copy()
        rover_shade = np.zeros(len(hits.k), dtype=bool)
        f_idx = np.flatnonzero(facing)
        if len(f_idx):
            origins = _rows(p, f_idx) + _SHADOW_EPS_M * _rows(n_geo, f_idx)
            blocked = self._world.occluded(origins, sun_site)
            lit[f_idx[blocked]] = False
            still = f_idx[~blocked]
            if len(still):
                by_rover = still[self._rover_blocks_sun(T, np.compress(~blocked, origins, axis=0), rover)]
                lit[by_rover] = False
                rover_shade[by_rover] = True
        return lit, rover_shade

    def _shade_world(self, hits: _WorldHits, light: _WorldLight, ifov_rad: float | None, out: _RayShading) -> None:
        """Radiance of terrain and rocks: textured albedo under the sun and the diffuse sky, or the baked light."""
        sun_site = light.sun_site
        n_s = self._world.smooth_normals(hits.tri, hits.uv)
        n_s = n_s * hits.sign
        cos_view = np.abs(np.einsum("ij,ij->i", n_s, hits.d_site))
        ifov = self.mast_ifov_rad if ifov_rad is None else float(ifov_rad)
        footprint = (hits.t_m * ifov / np.sqrt(np.maximum(cos_view, 0.1))).astype(np.float32)
        tex = self._log_albedo_texture(hits, n_s, footprint)
        albedo = self._albedo[hits.obj] * np.exp(np.clip(tex, -3.0, 3.0))
        cos_i = np.maximum(_dot(n_s, sun_site), 0.0) * light.lit
        diffuse = self._diffuse(-n_s[:, 2], sun_site)
        out.radiance[hits.k] = albedo * (cos_i + diffuse)
        baked = getattr(self.scene, "baked", None)
        if baked is not None:  # a world from products: where the left image saw the surface, it is the light
            value, seen = baked.sample(hits.p_site)
            cos_sun = np.maximum(_dot(n_s, sun_site), 0.0)
            dim = np.where(light.rover_shade, diffuse / np.maximum(cos_sun + diffuse, 1e-6), 1.0)
            out.radiance[hits.k[seen]] = (value * dim)[seen]

    def _log_albedo_texture(self, hits: _WorldHits, n_s: np.ndarray, footprint: np.ndarray) -> np.ndarray:
        """Each hit's log-albedo texture (soil and pebbles, or the rock's triplanar), zero when untextured;
        bumps the soil's smooth normals `n_s` in place by the pebbles' slopes."""
        p, obj = hits.p_site, hits.obj
        tex = np.zeros(len(hits.k), dtype=np.float32)
        soil = obj == OBJECT_TERRAIN
        if not self.textured:
            pass
        elif np.any(soil):
            s_idx = np.flatnonzero(soil)
            p_soil, footprint_soil = _rows(p, s_idx), footprint[s_idx]
            pebble_log_albedo, pebble_slope = self._textures.pebble(p_soil, footprint_soil)
            tex[s_idx] = (self._textures.soil(p_soil, footprint_soil) * self.scene.soil.texture_contrast
                          + pebble_log_albedo)
            bumped = _bumped_normals(_rows(n_s, s_idx), pebble_slope)
            for c in range(3):  # column by column: a scatter of (n, 3) rows runs slowly
                n_s[:, c][s_idx] = bumped[:, c]
        if self.textured and not np.all(soil):
            r_idx = np.flatnonzero(~soil)
            local = _rows(p, r_idx) + _rows(self._obj_offset, obj[r_idx])  # each rock its own part of the texture
            tex[r_idx] = self._textures.rock_triplanar(local, _rows(n_s, r_idx), footprint[r_idx]) * ROCK_TEXTURE_CONTRAST
        return tex

    def _diffuse(self, cos_tilt: np.ndarray, sun_site: np.ndarray) -> np.ndarray:
        """Sky and ground-reflected light on surfaces whose upward normal components are `cos_tilt`,
        under the scene's sky (`diffuse_light`)."""
        sun_el_deg = float(np.degrees(np.arcsin(np.clip(-sun_site[2], -1.0, 1.0))))
        soil = getattr(self.scene, "soil", None) or Soil()  # a world from products gives none
        return diffuse_light(cos_tilt, sun_el_deg, soil.albedo, self.scene.sun.optical_depth, self.sensor)

    def _sky_scale(self) -> float:
        """The scene's skylight over the default sky's: the sky's radiance and the rover body's ambient
        light follow the diffuse light (`SensorModel` gives both for the default sky)."""
        return skylight_to_beam(self.scene.sun.optical_depth) / SKYLIGHT_TO_BEAM

    def _rover_body_box(self) -> tuple[np.ndarray, np.ndarray]:
        if self._rover_static is None:
            self._rover_static = self.scene.body.mesh_static(self.mast)
        lo, hi = np.asarray(self._rover_static.bounds, dtype=float)
        return lo - 1e-3, hi + 1e-3

    @property
    def mast_ifov_rad(self) -> float:
        return 1.0 / self.mast.focal_px

    def _rover_blocks_sun(self, T: Pose, p_site: np.ndarray, rover: PosedRoverBody) -> np.ndarray:
        """(n,) bool: the rover body or mast stands between the points (site frame) and the sun."""
        sun_site = self.scene.sun.direction_site()
        out = np.zeros(len(p_site), dtype=bool)
        rel = p_site - T.translation_m
        el = np.radians(max(self.scene.sun.elevation_deg, 1.0))
        reach = min(2.0 / np.tan(el) + 2.0, 80.0)  # mast head ~1.6 m above the origin + body size
        horiz = np.hypot(rel[:, 0], rel[:, 1])
        toward_sun = (rel[:, 0] * sun_site[0] + rel[:, 1] * sun_site[1]) / max(float(np.hypot(*sun_site[:2])), 1e-9)
        cand = np.flatnonzero((horiz < reach) & (toward_sun < 1.5))
        if len(cand):
            p_rover = _rotate(_rows(p_site, cand) - T.translation_m, T.rotation.T)
            out[cand] = rover.occluded(p_rover, T.rotation.T @ sun_site)
        return out

    def _expose(self, radiance: np.ndarray, image_index: int, eye: int) -> tuple[np.ndarray, float]:
        """Auto exposure, shot + read noise and 12-bit quantisation -> (uint16 image, DN per radiance)."""
        s = self.sensor
        ref = float(np.percentile(radiance, s.percentile))
        k = s.target_dn / max(ref, 1e-9)
        dn = radiance.astype(np.float64) * k
        rng = np.random.default_rng([self.scene.seed, 7, int(image_index), eye])
        electrons = dn * s.gain_e_per_dn
        noisy = electrons + np.sqrt(np.maximum(electrons, 0.0)) * rng.standard_normal(dn.shape)
        noisy += s.read_noise_e * rng.standard_normal(dn.shape)
        image = np.clip(np.rint(noisy / s.gain_e_per_dn), 0, s.max_dn).astype(np.uint16)
        return image, float(k)


def _bumped_normals(n_up_site: np.ndarray, slope_xy: np.ndarray) -> np.ndarray:
    """Unit normals (n, 3) of the ground with small relief on it (clasts): the smooth upward normals
    (n, 3, site frame, +Z down) tilted by the relief's slope (n, 2), d(height up)/d(site x, y).

    The surface is z = z_ground(x, y) - h(x, y), whose upward normal is along
    (dz_ground/dx - dh/dx, dz_ground/dy - dh/dy, -1). Computed over contiguous columns; returns a view of
    a (3, n) array.
    """
    down = -np.minimum(n_up_site[:, 2], -1e-3)
    n = np.empty((3, len(n_up_site)))
    np.divide(n_up_site[:, 0], down, out=n[0])
    np.divide(n_up_site[:, 1], down, out=n[1])
    np.divide(n_up_site[:, 2], down, out=n[2])
    n[0] -= slope_xy[:, 0]
    n[1] -= slope_xy[:, 1]
    n /= np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    return n.T


def _rows(a: np.ndarray, idx: np.ndarray | slice) -> np.ndarray:
    """The rows idx of a (n, ...): np.take, four times the speed of a fancy index on (n, 3) rows; a view
    for a slice."""
    return a[idx] if isinstance(idx, slice) else np.take(a, idx, axis=0)


def _rotate(v: np.ndarray, R: np.ndarray) -> np.ndarray:
    """R @ v for each row of v (n, 3), without BLAS (whose threads only cost time at this size): each
    component summed in the order (x R[i, 0] + y R[i, 1]) + z R[i, 2], over contiguous columns (the (n, 1)
    by (3,) broadcast runs four times slower). Returns an (n, 3) view of a (3, n) array, in float64 when
    v or R is."""
    dtype = np.result_type(v.dtype, R.dtype)
    x, y, z = (v[:, j].astype(dtype) for j in range(3))
    out = np.empty((3, len(v)), dtype=dtype)
    for i in range(3):
        np.multiply(x, R[i, 0], out=out[i])
        out[i] += y * R[i, 1]
        out[i] += z * R[i, 2]
    return out.T


def _dot(v: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Row-wise dot product of v (n, 3) with one vector u (3,)."""
    return v[:, 0] * u[0] + v[:, 1] * u[1] + v[:, 2] * u[2]


def diffuse_light(cos_tilt: np.ndarray, sun_elevation_deg: float, ground_albedo: float, optical_depth: float,
                  sensor: SensorModel | None = None) -> np.ndarray:
    """The renderer's sky and ground-reflected light (tracker.daylight.diffuse_irradiance) on surfaces
    whose upward normal components are `cos_tilt`, under a sky of `optical_depth`, in the units where
    the sun's beam at normal incidence is 1, scaled by the sensor's skylight against the default sky's
    (float32)."""
    scale = (sensor or SensorModel()).ambient / SKYLIGHT_TO_BEAM
    skylight = skylight_to_beam(optical_depth)
    return (scale * diffuse_irradiance(np.asarray(cos_tilt, dtype=float), sun_elevation_deg, ground_albedo,
                                       skylight)).astype(np.float32)


def level_ground_light(sun: Sun, ground_albedo: float, sensor: SensorModel | None = None) -> float:
    """Direct plus diffuse light on level ground under the sun and sky (the renderer's units): what a
    flat soil pixel of albedo a shows as radiance a * this."""
    el = max(float(sun.elevation_deg), 0.0)
    direct = float(np.sin(np.radians(el)))
    return direct + float(diffuse_light(np.array([1.0]), el, ground_albedo, sun.optical_depth, sensor)[0])


def _rays_hit_box(origin: np.ndarray, dirs: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Indices of the rays from `origin` (3,) or their own origins (n, 3) along `dirs` (n, 3) that meet the
    box [lo, hi] ahead."""
    o = np.broadcast_to(np.asarray(origin, dtype=float), dirs.shape)
    if o.strides[0] == 0:  # one origin: its offsets to the box once, not once per ray
        o = o[:1]
    t_near = np.zeros(len(dirs))
    t_far = np.full(len(dirs), np.inf)
    for axis in range(3):
        d = dirs[:, axis]
        inv = 1.0 / np.where(np.abs(d) < 1e-300, 1e-300, d)
        a = (lo[axis] - o[:, axis]) * inv
        b = (hi[axis] - o[:, axis]) * inv
        t_near = np.maximum(t_near, np.minimum(a, b))
        t_far = np.minimum(t_far, np.maximum(a, b))
    return np.flatnonzero(t_far >= t_near)


def look_at_target(scene: Scene, T_site_rover: Pose, mast: NavcamMast | None = None) -> tuple[float, float]:
    """PMA (az, el) that centre the scene's target in the left Navcam for the rover at T_site_rover
    (mast: default the scene's flight mast)."""
    m = mast if mast is not None else scene_rover(scene)[1]
    return m.pointing_for(T_site_rover.inverse().apply(scene.target.p_site_m))


def benchmark_render(scene_name: str = "default", *, repeats: int = 5, full_repeats: int = 2,
                     renderer: Renderer | None = None,
                     downlink_rig: Callable[[Renderer], Any] | None = None) -> dict[str, float]:
    """Median times (ms) of a 161 x 161 stereo subframe pair and a 1024 x 1024 pair of a scene, each next
    to its floor: bare Embree first hits of the same rays, timed in the same run.

    Keys: render_subframe_pair_ms, render_full_frame_pair_ms (shaded, shadowed, textured, exposed),
    embree_subframe_pair_ms and
    embree_full_frame_pair_ms (first hits only, on the same number of rays), their ratios
    render_subframe_vs_embree and render_full_frame_vs_embree, scene_load_ms, renderer_setup_ms,
    ray_cache_ms (first-use unprojection of all pixels), triangles. Pass `renderer` to reuse one (then
    the load and setup times are 0). `downlink_rig(renderer)` gives a rig (`tracker.sim.rig.SimRig`) whose
    `render_pair(..., downlink=True)` adds render_downlinked_subframe_pair_ms and its ratio: the pair as
    the rover downlinks it, through the scene's error sources and ICER-like compression.
    """
    from tracker.sim.scene import load_scene

    t0 = time.perf_counter()
    scene = load_scene(scene_name) if renderer is None else renderer.scene
    t1 = time.perf_counter()
    if renderer is None:
        renderer = Renderer(scene)
    t2 = time.perf_counter()
    shot = BenchShot.of(renderer)
    renderer._rays_head(0)
    renderer._rays_head(1)
    t3 = time.perf_counter()
    out = _timed_pairs(shot, repeats, full_repeats)
    out.update({
        "scene_load_ms": 1e3 * (t1 - t0),
        "renderer_setup_ms": 1e3 * (t2 - t1),
        "ray_cache_ms": 1e3 * (t3 - t2),
        "triangles": float(len(scene.mesh.faces)),
        "subframe_px": 161.0,
    })
    if downlink_rig is not None:
        rig = downlink_rig(renderer)
        _put(out, "render_downlinked_subframe_pair", _timings(
            lambda i: rig.render_pair(shot.T, shot.az_rad, shot.el_rad, subframe=shot.subframe, image_index=i,
                                      downlink=True), repeats))
        out["render_downlinked_subframe_vs_embree"] = (out["render_downlinked_subframe_pair_ms"]
                                                       / out["embree_subframe_pair_ms"])
        out["render_downlinked_subframe_cpu_vs_embree"] = (out["render_downlinked_subframe_pair_cpu_ms"]
                                                           / out["embree_subframe_pair_cpu_ms"])
    out["render_subframe_vs_embree"] = out["render_subframe_pair_ms"] / out["embree_subframe_pair_ms"]
    out["render_full_frame_vs_embree"] = out["render_full_frame_pair_ms"] / out["embree_full_frame_pair_ms"]
    out["render_subframe_cpu_vs_embree"] = out["render_subframe_pair_cpu_ms"] / out["embree_subframe_pair_cpu_ms"]
    out["render_full_frame_cpu_vs_embree"] = (out["render_full_frame_pair_cpu_ms"]
                                              / out["embree_full_frame_pair_cpu_ms"])
    return out


@dataclass(frozen=True)
class BenchShot:
    """The benchmark's one view: the renderer, the rover's pose (its scene's start), the PMA angles (rad)
    that centre the target, and the paper's 161 x 161 VTT stereo subframe on the target's true projections."""

    renderer: Renderer
    T: Pose
    az_rad: float
    el_rad: float
    subframe: Subframe

    @staticmethod
    def of(renderer: Renderer) -> BenchShot:
        T = renderer.scene.rover_start
        az, el = look_at_target(renderer.scene, T, renderer.mast)
        left_cam, right_cam = renderer.mast.cameras(az, el)
        p_rover = T.inverse().apply(renderer.scene.target.p_site_m)
        subframe = (left_cam.project_one(p_rover)[:2], right_cam.project_one(p_rover)[:2], 161)
        return BenchShot(renderer=renderer, T=T, az_rad=az, el_rad=el, subframe=subframe)

    def site_rays(self, *, full: bool) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each eye's rays (origins, unit directions), site frame, of the subframe pair or the full frames:
        made before a clock starts, so that the floor is the Embree call alone."""
        renderer, T = self.renderer, self.T
        R_site_head = T.rotation @ renderer.mast.head_rotation(self.az_rad, self.el_rad)
        centres = renderer.mast.camera_centres(self.az_rad, self.el_rad)
        rays = []
        for eye, (x0, y0, w, h) in enumerate(renderer._windows(None if full else self.subframe)):
            d_site = _rotate(renderer._rays_window(eye, x0, y0, w, h), R_site_head)
            rays.append((np.broadcast_to(T.apply(centres[eye]), d_site.shape), d_site))
        return rays

    def bare_first_hits(self, rays: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """Embree first hits of the rays alone: the floor the render is timed against."""
        for origins, dirs in rays:
            self.renderer._world.first_hits(origins, dirs)


def _timed_pairs(shot: BenchShot, repeats: int, full_repeats: int) -> dict[str, float]:
    """Times (ms) of the rendered subframe and full-frame pairs and of bare Embree on their rays: the
    median wall time (`<name>_ms`) and the least CPU time (`<name>_cpu_ms`, which other processes on a
    shared machine disturb less)."""
    renderer, T, az, el, subframe = shot.renderer, shot.T, shot.az_rad, shot.el_rad, shot.subframe
    renderer.render_pair(T, az, el, subframe=subframe)  # warm-up
    sub_rays, full_rays = shot.site_rays(full=False), shot.site_rays(full=True)
    out: dict[str, float] = {}
    _put(out, "render_subframe_pair",
         _timings(lambda i: renderer.render_pair(T, az, el, subframe=subframe, image_index=i), repeats))
    _put(out, "embree_subframe_pair", _timings(lambda i: shot.bare_first_hits(sub_rays), repeats))
    _put(out, "render_full_frame_pair",
         _timings(lambda i: renderer.render_pair(T, az, el, image_index=i), full_repeats))
    _put(out, "embree_full_frame_pair", _timings(lambda i: shot.bare_first_hits(full_rays), full_repeats))
    return out


def _put(out: dict[str, float], name: str, timings: tuple[float, float]) -> None:
    out[f"{name}_ms"], out[f"{name}_cpu_ms"] = timings


def _timings(fn: Callable[[int], object], n: int) -> tuple[float, float]:
    """The median wall time and the least CPU time (ms) of `fn(i)` over i = 0 .. n - 1."""
    wall, cpu = [], []
    for i in range(n):
        w, c = time.perf_counter(), time.process_time()
        fn(i)
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - w)
    return 1e3 * statistics.median(wall), 1e3 * min(cpu)
