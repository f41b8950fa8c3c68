"""The simulated rover: its TRUE pose settled on the terrain, driven with slip, and its ESTIMATED pose
from wheel odometry + IMU (optionally corrected by visual odometry), as the MER mobility software has it.

Frames: site +X north, +Y east, +Z down; rover +X forward, +Y right, +Z down. The rover frame origin is
taken `RoverGeometry.origin_height_m` = 0.30 m above the ground along the ground normal, midway between
the middle wheels, so that the Navcam (about 1.23 m above the rover origin) sits about 1.5 m above the
ground. Drives are integrated in sub-steps (5 cm by default): each sub-step moves the rover by its
commanded motion less the slip, puts it back down on the terrain (z, roll and pitch from the heights
under its six wheels) and updates the estimate. Radii are signed: positive turns right (clockwise
seen from above). All randomness comes from generators seeded from `seed`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from tracker.errors import SceneError
from tracker.frames import Pose, rotation_z, ypr_from_rotation
from tracker.sim.autonav import (
    ArcChoice,
    AutonavParams,
    HeightMap,
    choose_arc,
    goal_in_level_frame,
    select_arc,
)
from tracker.sim.estimators import VisualOdometry, WheelOdometryImu
from tracker.sim.worldlike import RockField, TerrainLike, ground_z_m

ESTIMATORS = ("wheel", "visual")
_GRAVITY_SITE = np.array([0.0, 0.0, 1.0])


# The scene files' slip vocabulary (tracker.sim.scene.SlipParams) -> SlipModel fields.
_SCENE_SLIP_KEYS = ("along", "across", "slope_growth_per_deg", "noise", "yaw_drift_deg_per_m")


@dataclass(frozen=True)
class SlipModel:
    """How much the ground gives under the wheels (fractions of the commanded motion).

    along_base : along-track slip fraction on level ground (the rover covers (1 - slip) of the
        commanded distance)
    along_per_deg : added per degree of uphill grade along the direction of motion
    downhill_per_deg : removed per degree of downhill grade (the rover skids a little further)
    across_base : sideways drift on level ground, fraction of the distance driven (its side is drawn
        at random for each drive command)
    across_per_deg : sideways slide DOWNHILL, fraction of the distance driven per degree of cross
        slope (a turn in place slides per degree of slope over the corner wheels' path)
    along_sigma, across_sigma : std of the random part of those fractions, drawn once per command
    yaw_sigma_frac : std of the yaw slip of a turn in place, as a fraction of the commanded turn
    yaw_sigma_rad_per_m : std of the random heading slip while driving, per metre, drawn per command
    max_along : cap on the along-track slip fraction (near 1 the rover digs in)
    """

    along_base: float = 0.02
    along_per_deg: float = 0.01
    downhill_per_deg: float = 0.003
    across_base: float = 0.0
    across_per_deg: float = 0.004
    along_sigma: float = 0.02
    across_sigma: float = 0.01
    yaw_sigma_frac: float = 0.03
    yaw_sigma_rad_per_m: float = 0.003
    max_along: float = 0.9

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
                raise SceneError(f"slip.{f.name} must be a finite number, got {value!r}")
        for f in fields(self):
            if f.name not in ("along_base", "max_along") and getattr(self, f.name) < 0.0:
                raise SceneError(f"slip.{f.name} must be >= 0, got {getattr(self, f.name)!r}")
        if not 0.0 <= self.max_along < 1.0:
            raise SceneError(f"slip.max_along must be in [0, 1), got {self.max_along!r}")

    @staticmethod
    def none() -> SlipModel:
        """No slip at all (commanded motion is what happens)."""
        return SlipModel(**{f.name: 0.0 for f in fields(SlipModel) if f.name != "max_along"})

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> SlipModel:
        """From a mapping of SlipModel fields, or of a scene file's slip fields (`along`, `across`,
        `slope_growth_per_deg` (both per-degree growths), `noise` (both sigmas),
        `yaw_drift_deg_per_m`); missing keys take the defaults, unknown or mixed keys are refused."""
        own = [f.name for f in fields(cls)]
        keys = set(data)
        try:
            values = {str(k): float(v) for k, v in data.items()}
        except (TypeError, ValueError) as err:
            raise SceneError(f"slip: values must be numbers, got {dict(data)!r}") from err
        if keys <= set(own):
            return cls(**values)
        if keys <= set(_SCENE_SLIP_KEYS):
            out: dict[str, float] = {"downhill_per_deg": 0.0}
            if "along" in values:
                out["along_base"] = values["along"]
            if "across" in values:
                out["across_base"] = values["across"]
            if "slope_growth_per_deg" in values:
                out["along_per_deg"] = out["across_per_deg"] = values["slope_growth_per_deg"]
            if "noise" in values:
                out["along_sigma"] = out["across_sigma"] = values["noise"]
            if "yaw_drift_deg_per_m" in values:
                out["yaw_sigma_rad_per_m"] = float(np.deg2rad(values["yaw_drift_deg_per_m"]))
            return cls(**out)
        unknown = sorted(keys - set(own)) if keys & set(own) else sorted(keys - set(_SCENE_SLIP_KEYS))
        raise SceneError(f"slip: unknown key(s) {unknown}; allowed: either {own} or the scene file's "
                         f"{list(_SCENE_SLIP_KEYS)}")

    @classmethod
    def coerce(cls, value: Any) -> SlipModel:
        """A SlipModel from None (defaults), a SlipModel, a mapping, or an object with `to_dict()`
        (a scene's SlipParams)."""
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        if isinstance(value, Mapping):
            return cls.from_mapping(value)
        if hasattr(value, "to_dict"):
            return cls.from_mapping(value.to_dict())
        raise SceneError(f"slip: expected a SlipModel or a mapping of {[f.name for f in fields(cls)]}, "
                         f"got {value!r}")


@dataclass(frozen=True)
class RoverGeometry:
    """MER-like mobility geometry, rover frame (metres); the defaults match `tracker.sim.rover_body`.

    wheel_xy_m : (x, y) of the six wheel contacts (front, middle, rear; left and right)
    origin_height_m : rover origin above the wheel contact plane, along its normal
    The corner wheels' distance from the origin sets the sub-steps and the downhill slide of a turn
    in place.
    """

    wheel_xy_m: tuple[tuple[float, float], ...] = ((0.62, -0.6), (0.62, 0.6), (0.0, -0.6), (0.0, 0.6),
                                                   (-0.55, -0.6), (-0.55, 0.6))
    origin_height_m: float = 0.30

    def __post_init__(self) -> None:
        w = np.asarray(self.wheel_xy_m, dtype=float)
        if w.ndim != 2 or w.shape[1] != 2 or len(w) < 3 or not np.all(np.isfinite(w)):
            raise SceneError(f"RoverGeometry.wheel_xy_m must be 3 or more (x, y) pairs, got {self.wheel_xy_m!r}")
        if not np.isfinite(self.origin_height_m) or self.origin_height_m < 0.0:
            raise SceneError(f"RoverGeometry.origin_height_m must be >= 0, got {self.origin_height_m!r}")

    @staticmethod
    def from_body(body: Any) -> RoverGeometry:
        """From a scene's rover body (anything with `wheel_xy_m` and `origin_height_m`)."""
        return RoverGeometry(tuple((float(x), float(y)) for x, y in body.wheel_xy_m), float(body.origin_height_m))

    @property
    def turn_radius_m(self) -> float:
        """Distance of the farthest wheel from the origin (its path when turning in place)."""
        return float(np.max(np.hypot(*np.asarray(self.wheel_xy_m, dtype=float).T)))

    def wheel_contacts_rover_m(self) -> np.ndarray:
        """(n, 3) wheel contact points in the rover frame."""
        w = np.asarray(self.wheel_xy_m, dtype=float)
        return np.column_stack([w, np.full(len(w), self.origin_height_m)])


@dataclass(frozen=True)
class DriveRecord:
    """One drive command: what was commanded, what truly happened, what the rover believes.

    kind : "straight" | "arc" | "turn"
    commanded_radius_m : inf for straight, 0 for a turn in place; signed, + right
    commanded_delta, true_delta, estimated_delta : `T_start_end` in the rover frame at the start
    slip_site_m : (3,) integrated slip (commanded minus true motion of each sub-step, site frame)
    slip_yaw_rad : true minus commanded heading change
    visual_odometry : "off", "ok" (the estimate was corrected) or "failed" (wheel odometry kept)
    visual_odometry_reason : why it failed ("" unless failed and the estimator says)
    path_true_site_m, path_est_site_m : (n + 1, 3) rover origin after each sub-step, site frame
    """

    kind: str
    commanded_distance_m: float
    commanded_radius_m: float
    commanded_dyaw_rad: float
    commanded_delta: Pose
    true_delta: Pose
    estimated_delta: Pose
    T_site_rover_true_start: Pose
    T_site_rover_true_end: Pose
    T_site_rover_est_start: Pose
    T_site_rover_est_end: Pose
    slip_site_m: np.ndarray
    slip_yaw_rad: float
    true_distance_m: float
    visual_odometry: str
    path_true_site_m: np.ndarray = field(repr=False)
    path_est_site_m: np.ndarray = field(repr=False)
    visual_odometry_reason: str = ""

    @property
    def position_error_m(self) -> float:
        """|estimated - true| rover position at the end of the command."""
        return float(np.linalg.norm(self.T_site_rover_est_end.translation_m - self.T_site_rover_true_end.translation_m))

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "commanded_distance_m": self.commanded_distance_m,
            "commanded_radius_m": self.commanded_radius_m,  # inf (straight) becomes null in JSON
            "commanded_dyaw_rad": self.commanded_dyaw_rad,
            "T_site_rover_true_start": self.T_site_rover_true_start.to_dict(),
            "T_site_rover_true_end": self.T_site_rover_true_end.to_dict(),
            "T_site_rover_est_start": self.T_site_rover_est_start.to_dict(),
            "T_site_rover_est_end": self.T_site_rover_est_end.to_dict(),
            "slip_site_m": [float(v) for v in self.slip_site_m],
            "slip_yaw_rad": self.slip_yaw_rad,
            "true_distance_m": self.true_distance_m,
            "visual_odometry": self.visual_odometry,
            "position_error_m": self.position_error_m,
            "path_true_site_m": self.path_true_site_m.tolist(),
            "path_est_site_m": self.path_est_site_m.tolist(),
            **({"visual_odometry_reason": self.visual_odometry_reason} if self.visual_odometry_reason else {}),
        }


@dataclass(frozen=True)
class AutonavStep:
    """One Autonav cycle: the map, the arc chosen, and the drive (None when nothing safe or at goal)."""

    choice: ArcChoice
    height_map: HeightMap = field(repr=False)
    record: DriveRecord | None


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2.0 * np.pi) - np.pi)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (np.cross is slow for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _orthonormalized(T: Pose) -> Pose:
    """The pose with its rotation projected back onto SO(3): composing many deltas (each computed
    against a prior, T_prior^-1 @ T_new) would otherwise let rounding grow step after step."""
    u, _, vt = np.linalg.svd(T.rotation)
    R = u @ vt
    if np.linalg.det(R) < 0.0:
        u[:, -1] *= -1.0
        R = u @ vt
    return Pose(R, T.translation_m)


@dataclass(frozen=True)
class _CommandNoise:
    """The random slip of one drive command: along and across (fractions and m per m), yaw drift
    (rad per m) and the turn's error (fraction)."""

    along: float
    across: float
    yaw_rate: float
    turn: float


@dataclass(frozen=True)
class RoverOptions:
    """How a `RoverSim` drives and estimates, beyond its world, seed, estimator and start.

    slip : the slip model (default: the world's `slip`, else `SlipModel()`'s coercion of None)
    geometry : wheel layout and origin height (default: from the world's `body` if it has one)
    wheel_odometry : the wheel odometry + IMU error model (default `WheelOdometryImu()`)
    visual_odometry : the visual odometry model (default `VisualOdometry()`; a VisualOdometry is copied)
    substep_m : the drive's integration step (m, finite, > 0)
    settle_on_rocks : wheels climb the world's rocks (half-ellipsoids) when settling
    height_mapper : builds Autonav's map (`build(T_true, T_est, params, reach_m=)`), e.g. from stereo
        (tracker.sim.autonav_stereo); None: the truth plus noise
    """

    slip: SlipModel | Mapping[str, Any] | None = None
    geometry: RoverGeometry | None = None
    wheel_odometry: WheelOdometryImu | None = None
    visual_odometry: Any = None
    substep_m: float = 0.05
    settle_on_rocks: bool = True
    height_mapper: Any = None


class RoverSim:
    """A simulated MER rover on a world (anything with `terrain`, `rover_start`, and optionally `rocks`
    and `slip`: a `tracker.sim.scene.Scene` or a `tracker.sim.worldlike.SimpleWorld`).

    seed : seeds every random draw (slip, gyro and accelerometer noise, visual odometry, map noise);
        the same seed and the same commands give identical trajectories
    estimator : "wheel" (wheel odometry + IMU only) or "visual" (visual odometry on from the start; it
        can be switched with `set_visual_odometry`)
    start : T_site_rover to start from instead of the world's `rover_start` (x, y, yaw used)
    options : the slip, geometry, estimators' error models and settling (see `RoverOptions`)
    The estimate starts equal to the settled true start pose.
    """

    def __init__(self, world: Any, seed: int = 0, estimator: str = "wheel", *, start: Pose | None = None,
                 options: RoverOptions | None = None) -> None:
        opts = options if options is not None else RoverOptions()
        slip, geometry, substep_m = opts.slip, opts.geometry, opts.substep_m
        wheel_odometry, visual_odometry = opts.wheel_odometry, opts.visual_odometry
        if estimator not in ESTIMATORS:
            raise SceneError(f"RoverSim estimator must be one of {list(ESTIMATORS)}, got {estimator!r}")
        if not np.isfinite(substep_m) or substep_m <= 0.0:
            raise SceneError(f"RoverSim substep_m must be a finite number > 0, got {substep_m!r}")
        terrain = getattr(world, "terrain", None)
        if terrain is None or not hasattr(terrain, "surface_z_m"):
            raise SceneError(f"RoverSim needs a world with a terrain that has surface_z_m, got {world!r}")
        self.world = world
        self.terrain: TerrainLike = terrain
        rocks = list(getattr(world, "rocks", ()) or ())
        target_rock = getattr(getattr(world, "target", None), "rock", None)
        if target_rock is not None and hasattr(target_rock, "center_site_m"):
            rocks.append(target_rock)  # the wheels may climb the target rock too
        self.rocks: Sequence[Any] = tuple(rocks)
        self.rock_field = RockField.build(terrain, self.rocks)
        self.slip = SlipModel.coerce(slip if slip is not None else getattr(world, "slip", None))
        body = getattr(world, "body", None)
        if geometry is None and body is not None and hasattr(body, "wheel_xy_m"):
            geometry = RoverGeometry.from_body(body)
        self.geometry = geometry or RoverGeometry()
        self.wheel_odometry = wheel_odometry or WheelOdometryImu()
        # A private copy: VO keeps its session bias, which must not leak between rovers.
        self.visual_odometry_model: Any = (replace(visual_odometry or VisualOdometry())
                                           if visual_odometry is None or isinstance(visual_odometry, VisualOdometry)
                                           else visual_odometry)
        self.substep_m = float(substep_m)
        self.settle_on_rocks = opts.settle_on_rocks
        self.height_mapper = opts.height_mapper  # None: Autonav's map is the truth plus noise
        self.seed = int(seed)
        streams = np.random.SeedSequence(self.seed).spawn(4)
        self._rng_slip, self._rng_wheel, self._rng_visual, self._rng_map = (
            np.random.default_rng(s) for s in streams)
        start_pose = start if start is not None else getattr(world, "rover_start", None)
        if start_pose is None:
            start_pose = Pose.identity()
        x0, y0 = (float(v) for v in start_pose.translation_m[:2])
        self._T_true = self.settle(x0, y0, start_pose.yaw_rad)
        self._T_est = self._T_true
        self._visual_on = False
        self.odometer_m = 0.0
        self.history: list[DriveRecord] = []
        self.set_visual_odometry(estimator == "visual")

    @classmethod
    def from_scene(cls, scene: Any, seed: int = 0, estimator: str = "wheel", *, start: Pose | None = None,
                   options: RoverOptions | None = None) -> RoverSim:
        """A rover at `scene.rover_start` on `scene.terrain` among `scene.rocks`, with `scene.slip` unless
        `options` say otherwise (`tracker.sim.rig.rover_error_options` builds them from a scene's error
        sources)."""
        return cls(scene, seed, estimator, start=start, options=options)

    # ----- state -----
    @property
    def T_site_rover_true(self) -> Pose:
        return self._T_true

    @property
    def T_site_rover_est(self) -> Pose:
        return self._T_est

    @property
    def visual_odometry(self) -> bool:
        return self._visual_on

    @property
    def visual_odometry_on(self) -> bool:
        """Whether visual odometry corrects the pose estimate (MOB_VISODOM_ENABLE)."""
        return bool(self._visual_on)

    def set_visual_odometry(self, on: bool) -> None:
        """Switch visual odometry on or off (a new VO session draws a new systematic error)."""
        if on and not self._visual_on:
            self.visual_odometry_model.reset(self._rng_visual)
        self._visual_on = bool(on)

    def set_estimate(self, T_site_rover_est: Pose) -> None:
        """Overwrite the onboard estimate (e.g. a ground relocalisation or a new site)."""
        self._T_est = T_site_rover_est

    def ypr_true_rad(self) -> tuple[float, float, float]:
        """(yaw, pitch, roll) of the true pose, radians."""
        return ypr_from_rotation(self._T_true.rotation)

    # ----- contact with the ground -----
    def _ground_z(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        if self.settle_on_rocks and len(self.rock_field):
            return ground_z_m(self.terrain, self.rock_field, x, y)
        return np.asarray(self.terrain.surface_z_m(x, y), dtype=float).reshape(np.shape(x))

    def settle(self, x_m: float, y_m: float, yaw_rad: float) -> Pose:
        """T_site_rover of the rover put down with its origin above site (x_m, y_m), heading yaw_rad.

        The ground under it is the least-squares plane through the ground heights under its six wheel
        contacts (a rocker-bogie keeps all six on the ground); the rover's +Z is that plane's downward
        normal, its +X the plane's tangent along the heading (so the yaw stays yaw_rad), its origin
        origin_height_m above the plane along the normal.
        """
        wheels_rover = self.geometry.wheel_contacts_rover_m()
        h = self.geometry.origin_height_m
        c, s = np.cos(yaw_rad), np.sin(yaw_rad)
        R = rotation_z(yaw_rad)
        z_origin = 0.0
        for _ in range(2):
            contacts = np.array([x_m, y_m, z_origin]) + wheels_rover @ R.T
            zc = self._ground_z(contacts[:, 0], contacts[:, 1])
            if not np.all(np.isfinite(zc)):
                raise SceneError(f"rover at site ({x_m:.2f}, {y_m:.2f}) m is off the terrain (no ground under a wheel)")
            du = c * (contacts[:, 0] - x_m) + s * (contacts[:, 1] - y_m)
            dv = -s * (contacts[:, 0] - x_m) + c * (contacts[:, 1] - y_m)
            A = np.stack([np.ones(len(du)), du, dv], axis=-1)
            (a, b, g), *_ = np.linalg.lstsq(A, zc, rcond=None)
            x_axis = np.array([c, s, b])
            x_axis /= np.linalg.norm(x_axis)
            z_axis = _cross(x_axis, np.array([-s, c, g]))
            z_axis /= np.linalg.norm(z_axis)
            y_axis = _cross(z_axis, x_axis)
            R = np.stack([x_axis, y_axis, z_axis], axis=-1)
            # The plane point under the origin along the normal: origin xy + h * normal xy.
            pu = c * h * z_axis[0] + s * h * z_axis[1]
            pv = -s * h * z_axis[0] + c * h * z_axis[1]
            z_origin = float(a + b * pu + g * pv - h * z_axis[2])
        return Pose(R, np.array([x_m, y_m, z_origin]))

    # ----- drive primitives -----
    def drive_straight(self, distance_m: float) -> DriveRecord:
        """Drive straight ahead `distance_m` (negative: backward)."""
        return self._drive("straight", float(distance_m), np.inf, 0.0)

    def drive_arc(self, distance_m: float, radius_m: float) -> DriveRecord:
        """Drive `distance_m` along an arc of signed `radius_m` (+ turns right / clockwise from above;
        inf drives straight)."""
        radius_m = float(radius_m)
        if radius_m == 0.0 or np.isnan(radius_m):
            raise SceneError(f"drive_arc radius_m must be non-zero (use turn_in_place), got {radius_m!r}")
        return self._drive("straight" if np.isinf(radius_m) else "arc", float(distance_m), radius_m, 0.0)

    def turn_in_place(self, dyaw_rad: float) -> DriveRecord:
        """Turn in place by `dyaw_rad` (+ clockwise from above, toward the right)."""
        return self._drive("turn", 0.0, 0.0, float(dyaw_rad))

    def _drive(self, kind: str, distance_m: float, radius_m: float, dyaw_rad: float) -> DriveRecord:
        if not (np.isfinite(distance_m) and np.isfinite(dyaw_rad)):
            raise SceneError(f"drive command must be finite, got distance {distance_m!r} m, turn {dyaw_rad!r} rad")
        noise = self._command_noise()
        if kind == "turn":
            n = max(1, int(np.ceil(abs(dyaw_rad) * self.geometry.turn_radius_m / self.substep_m)))
        else:
            n = max(1, int(np.ceil(abs(distance_m) / self.substep_m)))
        ds = distance_m / n
        dth = dyaw_rad / n
        T_true_start, T_est_start = self._T_true, self._T_est
        path_true = [T_true_start.translation_m.copy()]
        path_est = [T_est_start.translation_m.copy()]
        slip_site = np.zeros(3)
        commanded_total = Pose.identity()
        true_length = 0.0
        for _ in range(n):
            T_prev = self._T_true
            cmd, slip_step = self._substep(kind, ds, dth, radius_m, noise)
            slip_site += slip_step
            commanded_total = commanded_total @ cmd
            true_length += float(np.linalg.norm(self._T_true.translation_m - T_prev.translation_m))
            path_true.append(self._T_true.translation_m.copy())
            path_est.append(self._T_est.translation_m.copy())
        vo_status, vo_reason = self._visual_update(T_true_start, T_est_start, commanded_total)
        path_est[-1] = self._T_est.translation_m.copy()
        self.odometer_m += abs(distance_m)
        record = DriveRecord(
            kind=kind,
            commanded_distance_m=distance_m,
            commanded_radius_m=radius_m,
            commanded_dyaw_rad=dyaw_rad if kind == "turn" else (0.0 if np.isinf(radius_m) else distance_m / radius_m),
            commanded_delta=commanded_total,
            true_delta=T_true_start.inverse() @ self._T_true,
            estimated_delta=T_est_start.inverse() @ self._T_est,
            T_site_rover_true_start=T_true_start,
            T_site_rover_true_end=self._T_true,
            T_site_rover_est_start=T_est_start,
            T_site_rover_est_end=self._T_est,
            slip_site_m=slip_site,
            slip_yaw_rad=_wrap(self._T_true.yaw_rad - T_true_start.yaw_rad
                               - ypr_from_rotation(commanded_total.rotation)[0]),
            true_distance_m=true_length,
            visual_odometry=vo_status,
            path_true_site_m=np.array(path_true),
            path_est_site_m=np.array(path_est),
            visual_odometry_reason=vo_reason,
        )
        self.history.append(record)
        return record

    def _substep(self, kind: str, ds: float, dth: float, radius_m: float,
                 noise: _CommandNoise) -> tuple[Pose, np.ndarray]:
        """One substep of a command: the true pose moved with its slip and settled on the ground, the
        wheel-odometry estimate moved; (the commanded step, the slip in the site frame)."""
        T_prev = self._T_true
        R_prev = T_prev.rotation
        yaw, pitch, _roll = ypr_from_rotation(R_prev)
        g_rover = R_prev.T @ _GRAVITY_SITE  # gravity in the rover frame; its x-y part points downhill
        if kind == "turn":
            cmd, dth_true, t_body = self._turn_substep(g_rover, dth, noise)
        else:
            cmd, dth_true, t_body = self._drive_substep(pitch, g_rover, ds, radius_m, noise)
        step_site = R_prev @ t_body
        x_new = float(T_prev.translation_m[0] + step_site[0])
        y_new = float(T_prev.translation_m[1] + step_site[1])
        self._T_true = self.settle(x_new, y_new, yaw + dth_true)
        true_delta = T_prev.inverse() @ self._T_true
        gravity_new = self._T_true.rotation.T @ _GRAVITY_SITE
        est_delta = self.wheel_odometry.update(true_delta, cmd, self._rng_wheel,
                                               T_site_rover_est=self._T_est, gravity_rover=gravity_new)
        self._T_est = _orthonormalized(self._T_est @ est_delta)
        return cmd, R_prev @ (cmd.translation_m - true_delta.translation_m)

    def _command_noise(self) -> _CommandNoise:
        """The random part of the slip, drawn once per command (a patch of soil, one turn)."""
        slip, rng = self.slip, self._rng_slip
        along = slip.along_sigma * float(rng.standard_normal())
        across = slip.across_sigma * float(rng.standard_normal())
        across += slip.across_base * (1.0 if rng.uniform() < 0.5 else -1.0)
        yaw_rate = slip.yaw_sigma_rad_per_m * float(rng.standard_normal())
        turn = slip.yaw_sigma_frac * float(rng.standard_normal())
        return _CommandNoise(along, across, yaw_rate, turn)

    def _turn_substep(self, g_rover: np.ndarray, dth: float,
                      noise: _CommandNoise) -> tuple[Pose, float, np.ndarray]:
        """(commanded step, true yaw change, true body-frame translation) of one turn-in-place substep:
        the turn's own error, and a slide downhill in proportion to the slope and the wheels' travel."""
        cmd = Pose(rotation_z(dth), np.zeros(3))
        dth_true = dth * (1.0 + noise.turn)
        horiz = np.hypot(g_rover[0], g_rover[1])
        slide = np.zeros(2)
        if horiz > 1e-9:
            slope_deg = float(np.rad2deg(np.arcsin(min(horiz, 1.0))))
            slide_m = (self.slip.across_per_deg * slope_deg
                       * abs(dth) * self.geometry.turn_radius_m)
            slide = slide_m * g_rover[:2] / horiz
        return cmd, dth_true, np.array([slide[0], slide[1], 0.0])

    def _drive_substep(self, pitch: float, g_rover: np.ndarray, ds: float, radius_m: float,
                       noise: _CommandNoise) -> tuple[Pose, float, np.ndarray]:
        """(commanded step, true yaw change, true body-frame translation) of one straight or arc substep
        of `ds` metres: slip along the motion by the grade, across it by the cross slope, yaw drift."""
        slip = self.slip
        direction = 1.0 if ds >= 0.0 else -1.0
        grade_deg = float(np.rad2deg(pitch)) * direction  # + uphill along the motion
        frac = slip.along_base + noise.along + (
            slip.along_per_deg * grade_deg if grade_deg >= 0.0 else slip.downhill_per_deg * grade_deg)
        frac = float(np.clip(frac, -0.5, slip.max_along))
        ds_true = ds * (1.0 - frac)
        cross_deg = float(np.rad2deg(np.arcsin(np.clip(g_rover[1], -1.0, 1.0))))  # + right side low
        lateral = (slip.across_per_deg * cross_deg + noise.across) * abs(ds)
        if np.isinf(radius_m):
            chord_c = np.array([ds, 0.0])
            chord_t = np.array([ds_true, 0.0])
            th_c, th_t = 0.0, 0.0
        else:
            th_c, th_t = ds / radius_m, ds_true / radius_m
            chord_c = radius_m * np.array([np.sin(th_c), 1.0 - np.cos(th_c)])
            chord_t = radius_m * np.array([np.sin(th_t), 1.0 - np.cos(th_t)])
        cmd = Pose(rotation_z(th_c), np.array([chord_c[0], chord_c[1], 0.0]))
        dth_true = th_t + noise.yaw_rate * abs(ds)
        return cmd, dth_true, np.array([chord_t[0], chord_t[1] + lateral, 0.0])

    def _visual_update(self, T_true_start: Pose, T_est_start: Pose, commanded_total: Pose) -> tuple[str, str]:
        """(status, reason) of visual odometry over the command just driven ("off" when it is off); on
        success the pose estimate becomes the start estimate moved by VO's motion."""
        if not self._visual_on:
            return "off", ""
        # the poses let an image VO (tracker.sim.visodom_images) render its pairs; the wheel
        # estimate of the command is its prior
        vo_delta = self.visual_odometry_model.try_update(
            T_true_start.inverse() @ self._T_true, commanded_total, self._rng_visual,
            T_site_rover_true_start=T_true_start, T_site_rover_true_end=self._T_true,
            prior_delta=T_est_start.inverse() @ self._T_est)
        if vo_delta is None:
            return "failed", str(getattr(self.visual_odometry_model, "last_failure", "") or "")
        self._T_est = _orthonormalized(T_est_start @ vo_delta)
        return "ok", ""

    # ----- steering helpers -----
    def _pose(self, estimated: bool) -> Pose:
        return self._T_est if estimated else self._T_true

    def goal_in_rover_level(self, goal_site_xy: Any, estimated: bool = True) -> np.ndarray:
        """The goal (2,) in the rover's local level frame (forward, right), metres."""
        return goal_in_level_frame(self._pose(estimated), goal_site_xy)

    def heading_to(self, goal_site_xy: Any, estimated: bool = True) -> float:
        """Site azimuth (rad, clockwise from north) from the rover to the goal."""
        g = np.asarray(goal_site_xy, dtype=float).reshape(-1)[:2]
        d = g - self._pose(estimated).translation_m[:2]
        return float(np.arctan2(d[1], d[0]))

    def heading_error_to(self, goal_site_xy: Any, estimated: bool = True) -> float:
        """The turn (rad, + clockwise, in [-pi, pi)) that points the rover at the goal."""
        return _wrap(self.heading_to(goal_site_xy, estimated) - self._pose(estimated).yaw_rad)

    def distance_to(self, goal_site_xy: Any, estimated: bool = True) -> float:
        """Horizontal distance (m) from the rover origin to the goal."""
        return float(np.hypot(*self.goal_in_rover_level(goal_site_xy, estimated)))

    def step_toward(
        self,
        goal_site_xy: Any,
        step_m: float,
        *,
        radius_limit_m: float = 1.0,
        turn_threshold_rad: float = float(np.deg2rad(30.0)),
    ) -> DriveRecord | None:
        """One blind step toward the goal, steering on the estimated pose (as MER blind mobility does).

        If the goal bearing is off by more than turn_threshold_rad: turn in place to face it (this
        call then drives no distance). Otherwise: drive the arc tangent to the heading that passes
        through the goal (its radius no tighter than radius_limit_m), at most step_m and no farther
        than the goal. None when the rover is already at the goal.
        """
        if not np.isfinite(step_m) or step_m <= 0.0:
            raise SceneError(f"step_toward step_m must be a finite number > 0, got {step_m!r}")
        u, v = self.goal_in_rover_level(goal_site_xy, estimated=True)
        dist = float(np.hypot(u, v))
        if dist < 1e-6:
            return None
        err = self.heading_error_to(goal_site_xy, estimated=True)
        if abs(err) > turn_threshold_rad:
            return self.turn_in_place(err)
        if abs(v) < 1e-4 * dist:
            return self.drive_straight(min(step_m, dist))
        radius = float((u * u + v * v) / (2.0 * v))
        if abs(radius) < radius_limit_m:
            # Too sharp to reach the goal on one arc: the tightest allowed arc, for the goal distance.
            return self.drive_arc(min(step_m, dist), float(np.copysign(radius_limit_m, radius)))
        return self.drive_arc(min(step_m, _arc_length_to_m(u, v, radius)), radius)

    def execute(self, choice: ArcChoice) -> DriveRecord | None:
        """Drive an Autonav choice: its arc, straight line or turn in place; None if it does not move
        (refused, or at the goal)."""
        if not choice.moves or choice.radius_m is None:
            return None
        if choice.radius_m == 0.0:
            return self.turn_in_place(choice.dyaw_rad)
        return self.drive_arc(choice.distance_m, choice.radius_m)

    def choose_arc(self, goal_site_xy: Any, step_m: float, *, params: AutonavParams | None = None) -> ArcChoice:
        """Autonav path selection from here: a height map of the ground around the TRUE rover
        (heights from the terrain and rocks plus noise stand in for stereo), the goal placed with the
        ESTIMATED pose; the map noise comes from this rover's seeded generator. With a `height_mapper`
        (tracker.sim.autonav_stereo) the map is the stereo of rendered wedges placed with the estimate."""
        if self.height_mapper is not None:
            from tracker.sim.autonav_stereo import stereo_autonav_params

            p = stereo_autonav_params(params)
            hmap = self.height_mapper.build(self._T_true, self._T_est, p, reach_m=max(step_m, p.lookahead_m))
            return select_arc(hmap, goal_in_level_frame(self._T_est, goal_site_xy), step_m, p)
        return choose_arc(self.world, self._T_est, goal_site_xy, step_m, rng=self._rng_map, params=params,
                          T_site_rover_true=self._T_true, rocks=self.rock_field)

    def autonav_step(self, goal_site_xy: Any, step_m: float, *, params: AutonavParams | None = None) -> AutonavStep:
        """One Autonav cycle: choose an arc (`choose_arc`) and drive it (`execute`)."""
        choice = self.choose_arc(goal_site_xy, step_m, params=params)
        record = self.execute(choice)
        assert choice.height_map is not None
        return AutonavStep(choice=choice, height_map=choice.height_map, record=record)


def _arc_length_to_m(u_m: float, v_m: float, radius_m: float) -> float:
    """Length of the arc of signed radius (+ right) tangent to the heading at the origin, from the
    origin to the point (u_m forward, v_m right) that lies on it."""
    # On the arc: (u, v) = (R sin th, R (1 - cos th)), th = s / R has the sign of R.
    th = float(np.arctan2(u_m / radius_m, 1.0 - v_m / radius_m))
    if radius_m > 0.0 and th < 0.0:
        th += 2.0 * np.pi
    if radius_m < 0.0 and th > 0.0:
        th -= 2.0 * np.pi
    return float(radius_m * th)
