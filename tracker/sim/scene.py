"""Simulator scenes: YAML files (terrain, rocks, target, sun, slip, rover start) turned into a `Scene`.

Scenes ship in `tracker/sim/scenes/*.yaml`; `load_scene` takes a name from there or a path. Site frame:
+X north, +Y east, +Z down (terrain height above datum is -z); angles in the files are degrees.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from tracker.daylight import NET_FLUX_ZENITH0_TABLE, OPTICAL_DEPTH
from tracker.errors import SceneError
from tracker.frames import Pose, direction_from_azimuth_elevation
from tracker.mars import DEFAULT_LATITUDE_DEG
from tracker.mast import NavcamMast
from tracker.sim.error_sources import ErrorSources
from tracker.sim.rocks import Corridor, KeepOut, Rock, RockScatter, make_rock, place_rocks
from tracker.sim.rover_body import RoverBody
from tracker.sim.terrain import Terrain, TerrainSpec
from tracker.sim.triangle_mesh import TriangleMesh
from tracker.support.safe_yaml import YamlRefusedError, load_yaml_file

GENERIC_ROVER = "generic"
#: a scene's `rover:` -> (the INSTRUMENT_HOST_ID its products are labelled with, its flight Navcam mast).
#: "MER1": Opportunity's geometry measured on a real MER1 label (`NavcamMast.opportunity()`); "generic":
#: the simulator's own MER-like mast, labelled MER2 (a simulated Spirit would need its label to tell the
#: two apart: `ground.designate.mast_for` reads a simulated MER2 product with the generic mast)
SIM_ROVERS: dict[str, tuple[str, Callable[[], NavcamMast]]] = {
    "MER1": ("MER1", NavcamMast.opportunity),
    GENERIC_ROVER: ("MER2", NavcamMast),
}

_MARS_OBLIQUITY_DEG = 25.19

# object ids carried per face of `Scene.mesh` (and per pixel by the renderer)
OBJECT_SKY = -1
OBJECT_ROVER = -2
OBJECT_TERRAIN = 0
OBJECT_TARGET = 1
OBJECT_FIRST_ROCK = 2


# ----- parts of a scene ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Sun:
    """The sun seen from the site: azimuth clockwise from north, elevation above the horizon (deg).

    local_solar_time_h, latitude_deg, solar_longitude_deg : where the angles came from (None when the
    scene gave azimuth/elevation directly).
    optical_depth : the dust's visible optical depth tau: how much of the light is the sky's
        (`tracker.daylight.skylight_to_beam`)
    """

    azimuth_deg: float
    elevation_deg: float
    local_solar_time_h: float | None = None
    latitude_deg: float | None = None
    solar_longitude_deg: float | None = None
    optical_depth: float = OPTICAL_DEPTH

    @staticmethod
    def from_solar_time(local_solar_time_h: float, latitude_deg: float, solar_longitude_deg: float = 0.0, *,
                        optical_depth: float = OPTICAL_DEPTH) -> Sun:
        """Sun position for a local true solar time (hours, 12 = noon) at a latitude on Mars.

        Declination from the solar longitude Ls: sin(dec) = sin(25.19 deg) sin(Ls).
        """
        lat = np.radians(latitude_deg)
        dec = np.arcsin(np.sin(np.radians(_MARS_OBLIQUITY_DEG)) * np.sin(np.radians(solar_longitude_deg)))
        hour = np.radians(15.0 * (local_solar_time_h - 12.0))
        sin_el = np.sin(lat) * np.sin(dec) + np.cos(lat) * np.cos(dec) * np.cos(hour)
        el = np.arcsin(np.clip(sin_el, -1.0, 1.0))
        az = np.arctan2(-np.cos(dec) * np.sin(hour),
                        np.cos(lat) * np.sin(dec) - np.sin(lat) * np.cos(dec) * np.cos(hour))
        return Sun(azimuth_deg=float(np.degrees(az) % 360.0), elevation_deg=float(np.degrees(el)),
                   local_solar_time_h=float(local_solar_time_h), latitude_deg=float(latitude_deg),
                   solar_longitude_deg=float(solar_longitude_deg), optical_depth=float(optical_depth))

    def at_local_solar_time(self, local_solar_time_h: float) -> Sun:
        """This sun moved to another local true solar time (same latitude, Ls and dust; a sun given by
        azimuth and elevation is placed at Gusev's latitude and Ls 0), refused below 0.5 deg elevation."""
        lat = self.latitude_deg if self.latitude_deg is not None else DEFAULT_LATITUDE_DEG
        ls = self.solar_longitude_deg if self.solar_longitude_deg is not None else 0.0
        sun = Sun.from_solar_time(float(local_solar_time_h), lat, ls, optical_depth=self.optical_depth)
        if sun.elevation_deg < 0.5:
            raise SceneError(f"local solar time {local_solar_time_h} h puts the sun below the horizon at latitude "
                             f"{lat} deg (elevation {sun.elevation_deg:.1f} deg); allowed: daytime with elevation >= 0.5 deg")
        return sun

    def direction_site(self) -> np.ndarray:
        """Unit vector (3,) from the ground toward the sun, site frame (+Z down)."""
        return direction_from_azimuth_elevation(np.radians(self.azimuth_deg), np.radians(self.elevation_deg))

    def to_dict(self) -> dict[str, Any]:
        return {"azimuth_deg": self.azimuth_deg, "elevation_deg": self.elevation_deg,
                "local_solar_time_h": self.local_solar_time_h, "latitude_deg": self.latitude_deg,
                "solar_longitude_deg": self.solar_longitude_deg, "optical_depth": self.optical_depth}


@dataclass(frozen=True)
class SlipParams:
    """Wheel slip of the simulated rover (data only; `tracker.sim.rover` applies it).

    along : fraction of the commanded distance lost along track on level ground
    across : sideways drift as a fraction of the distance driven on level ground
    slope_growth_per_deg : added to both fractions per degree of slope (along-track with the
        up-slope component, across-track with the cross-slope component)
    noise : 1-sigma random part of each fraction, per drive step
    yaw_drift_deg_per_m : 1-sigma heading drift per metre driven
    """

    along: float = 0.02
    across: float = 0.01
    slope_growth_per_deg: float = 0.008
    noise: float = 0.01
    yaw_drift_deg_per_m: float = 0.3

    def fractions(self, upslope_deg: float, cross_slope_deg: float = 0.0) -> tuple[float, float]:
        """(along, across) slip fractions without the random part for the given slope components."""
        along = self.along + self.slope_growth_per_deg * max(float(upslope_deg), 0.0)
        across = self.across + self.slope_growth_per_deg * abs(float(cross_slope_deg))
        return along, across

    def to_dict(self) -> dict[str, float]:
        return {"along": self.along, "across": self.across, "slope_growth_per_deg": self.slope_growth_per_deg,
                "noise": self.noise, "yaw_drift_deg_per_m": self.yaw_drift_deg_per_m}


@dataclass(frozen=True)
class Soil:
    """Surface brightness of the ground: mean albedo and the contrast of its texture (0..1)."""

    albedo: float = 0.22
    texture_contrast: float = 0.3


@dataclass(frozen=True)
class RockPopulation:
    """The rock field a scene file asks for: `count` rocks in the finely meshed area and `far_count`
    beyond it, sizes (longest extent, m) in `size_range_m` on a power law of `size_exponent`."""

    count: int = 200
    far_count: int = 100
    size_range_m: tuple[float, float] = (0.05, 0.6)
    size_exponent: float = 2.5


@dataclass(frozen=True)
class Target:
    """The VTT target rock.

    p_site_m : (3,) metres, the rock's centre (above its ground point, at half its exposed height)
    size_m : longest horizontal extent; height_m : exposed height; rock : its mesh and albedo
    """

    p_site_m: np.ndarray
    size_m: float
    height_m: float
    rock: Rock = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {"p_site_m": [float(v) for v in self.p_site_m], "size_m": self.size_m, "height_m": self.height_m}


@dataclass(frozen=True, eq=False)
class Scene:
    """A simulated site: terrain, rocks, the target, the sun, slip, and where the rover starts.

    rover : which rover's geometry the simulator flies (`SIM_ROVERS`): "MER1" Opportunity's measured mast,
        or "generic" the simulator's own MER-like mast
    rover_start : `T_site_rover` of the rover settled on the terrain at the start
    rocks : the rock field (the target is not in it; see `target`)
    max_slope_deg, mean_slope_deg : terrain slope at rover scale (1 m) over the finely meshed area
    """

    name: str
    description: str
    source: str
    seed: int
    terrain: Terrain
    rocks: tuple[Rock, ...]
    target: Target
    rover_start: Pose
    sun: Sun
    slip: SlipParams
    soil: Soil
    body: RoverBody
    max_slope_deg: float
    mean_slope_deg: float
    errors: ErrorSources = field(default_factory=ErrorSources.ideal)
    rock_population: RockPopulation = field(default_factory=RockPopulation)
    rover: str = GENERIC_ROVER

    @property
    def local_solar_time_h(self) -> float | None:
        return self.sun.local_solar_time_h

    @property
    def latitude_deg(self) -> float | None:
        return self.sun.latitude_deg

    def with_local_solar_time(self, local_solar_time_h: float) -> Scene:
        """The same scene with the sun moved to another local true solar time (`Sun.at_local_solar_time`)."""
        return dataclasses.replace(self, sun=self.sun.at_local_solar_time(local_solar_time_h))

    def settle(self, x_m: float, y_m: float, yaw_rad: float) -> Pose:
        """`T_site_rover` of the rover standing on this terrain at site (x, y) with heading yaw."""
        return self.body.settle(self.terrain, x_m, y_m, yaw_rad)

    @functools.cached_property
    def target_mesh(self) -> TriangleMesh:
        return self.target.rock.mesh()

    @functools.cached_property
    def _mesh_and_ids(self) -> tuple[TriangleMesh, np.ndarray]:
        v_t, f_t = self.terrain.mesh_arrays()
        verts = [v_t, self.target.rock.vertices_site_m]
        faces = [f_t, self.target.rock.faces + len(v_t)]
        ids = [np.full(len(f_t), OBJECT_TERRAIN), np.full(len(self.target.rock.faces), OBJECT_TARGET)]
        offset = len(v_t) + len(self.target.rock.vertices_site_m)
        for i, rock in enumerate(self.rocks):
            verts.append(rock.vertices_site_m)
            faces.append(rock.faces + offset)
            ids.append(np.full(len(rock.faces), OBJECT_FIRST_ROCK + i))
            offset += len(rock.vertices_site_m)
        mesh = TriangleMesh(np.concatenate(verts), np.concatenate(faces))
        face_ids = np.concatenate(ids).astype(np.int32)
        face_ids.setflags(write=False)
        return mesh, face_ids

    @property
    def mesh(self) -> TriangleMesh:
        """Terrain + target + rocks as one mesh (site frame), built on first use and cached."""
        return self._mesh_and_ids[0]

    @property
    def face_object_id(self) -> np.ndarray:
        """(n_faces,) int32: OBJECT_TERRAIN, OBJECT_TARGET or OBJECT_FIRST_ROCK + index into `rocks`."""
        return self._mesh_and_ids[1]

    def object_albedo(self) -> np.ndarray:
        """Mean albedo per object id (index = id): terrain, target, then each rock."""
        return np.array([self.soil.albedo, self.target.rock.albedo] + [r.albedo for r in self.rocks])

    def to_dict(self) -> dict[str, Any]:
        x0, x1, y0, y1 = self.terrain.extent_m
        f0, f1, g0, g1 = self.terrain.fine_extent_m
        yaw = self.rover_start.yaw_rad
        return {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "seed": self.seed,
            "rover": self.rover,
            "target": self.target.to_dict(),
            "rover_start": {"T_site_rover": self.rover_start.to_dict(),
                            "yaw_deg": float(np.degrees(yaw))},
            "sun": self.sun.to_dict(),
            "local_solar_time_h": self.local_solar_time_h,
            "latitude_deg": self.latitude_deg,
            "slopes": {"max_slope_deg": self.max_slope_deg, "mean_slope_deg": self.mean_slope_deg,
                       "regional_slope_deg": self.terrain.spec.slope_deg,
                       "regional_slope_azimuth_deg": self.terrain.spec.slope_azimuth_deg},
            "max_slope_deg": self.max_slope_deg,
            "rock_count": len(self.rocks),
            "terrain": {"extent_m": [x0, x1, y0, y1], "fine_extent_m": [f0, f1, g0, g1],
                        "fine_cell_m": self.terrain.cell_m, "coarse_cell_m": self.terrain.coarse_cell_m},
            "slip": self.slip.to_dict(),
            "soil": {"albedo": self.soil.albedo, "texture_contrast": self.soil.texture_contrast},
            "errors": self.errors.to_dict(),
        }


# ----- reading scene files ------------------------------------------------------------------------
class _Fields:
    """Typed access to one mapping of a scene file, with errors naming file, field and allowed values."""

    def __init__(self, source: str, prefix: str, data: Any, allowed: tuple[str, ...]) -> None:
        self.source = source
        self.prefix = prefix
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            shown = type(data).__name__  # never echo the content: the "scene" may be any file
            raise SceneError(f"{source}: field {prefix or '(top level)'} must be a mapping, got a {shown}")
        unknown = sorted(str(k) for k in data if k not in allowed)
        if unknown:
            raise SceneError(f"{source}: unknown field {self._name(unknown[0])}; allowed in "
                             f"{prefix or 'the top level'}: {', '.join(allowed)}")
        self.data = data

    def _name(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def has(self, key: str) -> bool:
        return key in self.data and self.data[key] is not None

    def sub(self, key: str, allowed: tuple[str, ...]) -> _Fields:
        return _Fields(self.source, self._name(key), self.data.get(key), allowed)

    def number(self, key: str, default: float | None, lo: float, hi: float) -> float:
        if not self.has(key):
            if default is None:
                raise SceneError(f"{self.source}: missing field {self._name(key)} (a number in [{lo}, {hi}])")
            return float(default)
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
            raise SceneError(f"{self.source}: field {self._name(key)} must be a number in [{lo}, {hi}], got {v!r}")
        if not lo <= float(v) <= hi:
            raise SceneError(f"{self.source}: field {self._name(key)} = {v} is out of range; allowed [{lo}, {hi}]")
        return float(v)

    def integer(self, key: str, default: int | None, lo: int, hi: int) -> int:
        if not self.has(key):
            if default is None:
                raise SceneError(f"{self.source}: missing field {self._name(key)} (an integer in [{lo}, {hi}])")
            return int(default)
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise SceneError(f"{self.source}: field {self._name(key)} must be an integer in [{lo}, {hi}], got {v!r}")
        if not lo <= v <= hi:
            raise SceneError(f"{self.source}: field {self._name(key)} = {v} is out of range; allowed [{lo}, {hi}]")
        return int(v)

    def text(self, key: str, default: str | None) -> str:
        if not self.has(key):
            if default is None:
                raise SceneError(f"{self.source}: missing field {self._name(key)} (a string)")
            return default
        v = self.data[key]
        if not isinstance(v, str):
            raise SceneError(f"{self.source}: field {self._name(key)} must be a string, got {v!r}")
        return v

    def vector(self, key: str, n: int, default: tuple[float, ...] | None, lo: float, hi: float) -> tuple[float, ...]:
        what = f"a list of {n} numbers in [{lo}, {hi}]"
        if not self.has(key):
            if default is None:
                raise SceneError(f"{self.source}: missing field {self._name(key)} ({what})")
            return default
        v = self.data[key]
        ok = isinstance(v, list | tuple) and len(v) == n and all(
            isinstance(e, int | float) and not isinstance(e, bool) and np.isfinite(e) and lo <= e <= hi for e in v)
        if not ok:
            raise SceneError(f"{self.source}: field {self._name(key)} must be {what}, got {v!r}")
        return tuple(float(e) for e in v)

    def xy(self, key: str, default: tuple[float, float] | None) -> tuple[float, float]:
        v = self.vector(key, 2, default, -1e4, 1e4)
        return (v[0], v[1])

    def box(self, key: str, default: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        v = self.vector(key, 4, default, -1e4, 1e4)
        return (v[0], v[1], v[2], v[3])


_TOP = ("name", "description", "seed", "rover", "terrain", "rocks", "target", "rover_start", "sun", "soil", "slip",
        "errors")
_TERRAIN = ("size_m", "center_m", "fine_cell_m", "coarse_factor", "fine_region_m", "fine_margin_m",
            "roughness_rms_m", "spectral_exponent", "min_wavelength_m", "max_wavelength_m", "slope_deg",
            "slope_azimuth_deg")
_ROCKS = ("count", "far_count", "size_range_m", "size_exponent", "corridor_half_width_m",
          "corridor_max_size_m", "keep_out")
_TARGET = ("position_m", "size_m", "height_m", "clearance_m", "albedo", "lookalike_offset_m")
_ROVER = ("position_m", "yaw_deg", "clearance_m")
_SUN = ("local_solar_time_h", "latitude_deg", "solar_longitude_deg", "earth_date_utc", "azimuth_deg", "elevation_deg",
        "optical_depth")
_SOIL = ("albedo", "texture_contrast")
_SLIP = ("along", "across", "slope_growth_per_deg", "noise", "yaw_drift_deg_per_m")
#: the allowed range of each `slip:` field of a scene file (defaults: `SlipParams()`)
SLIP_RANGES: dict[str, tuple[float, float]] = {
    "along": (0.0, 1.0), "across": (0.0, 1.0), "slope_growth_per_deg": (0.0, 0.1), "noise": (0.0, 0.5),
    "yaw_drift_deg_per_m": (0.0, 20.0)}
_KEEP_OUT = ("center_m", "radius_m")

def simulated_mast(instrument_host_id: str) -> NavcamMast:
    """The flight Navcam mast of a simulated product labelled `instrument_host_id` (MER1: Opportunity's;
    any other: the generic rover's, which `SIM_ROVERS` labels MER2)."""
    host = instrument_host_id.strip().upper()
    for name, (label_host, make) in SIM_ROVERS.items():
        if name != GENERIC_ROVER and label_host == host:
            return make()
    return SIM_ROVERS[GENERIC_ROVER][1]()


def scene_rover(world: Any) -> tuple[str, NavcamMast]:
    """(INSTRUMENT_HOST_ID, flight Navcam mast) of a scene by its `rover:`; a world without one (built from
    products, or an analytic test world) flies the generic rover."""
    host, mast = SIM_ROVERS[getattr(world, "rover", GENERIC_ROVER)]
    return host, mast()


def scene_dir() -> Path:
    """The folder of the scenes shipped with the package."""
    return Path(str(resources.files("tracker.sim") / "scenes"))


def list_scenes() -> list[str]:
    """Names of the scenes shipped with the package (sorted)."""
    d = scene_dir()
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []


def _resolve(name_or_path: str | Path) -> Path:
    s = str(name_or_path)
    p = Path(s)
    if p.suffix.lower() in (".yaml", ".yml") or p.exists() or "/" in s:
        if not p.is_file():
            raise SceneError(f"scene file {s} does not exist")
        return p
    candidate = scene_dir() / f"{s}.yaml"
    if not candidate.is_file():
        raise SceneError(f"unknown scene {s!r}; known scenes: {', '.join(list_scenes())} (or give a .yaml path)")
    return candidate


_MAX_SCENE_BYTES = 1 << 20

def load_scene(name_or_path: str | Path) -> Scene:
    """Load a shipped scene by name (see `list_scenes`) or a scene YAML file by path."""
    return build_world(read_scene_spec(name_or_path))


def read_scene_spec(name_or_path: str | Path) -> SceneSpec:
    """The spec of a shipped scene (by name) or of a scene file (by path), read and checked."""
    data, path = read_scene_data(name_or_path)
    return parse_scene_spec(data, source=str(path), default_name=path.stem)


def read_scene_data(name_or_path: str | Path) -> tuple[Any, Path]:
    """The parsed YAML of a shipped scene (by name) or a scene file (by path), and its file: the one
    reader of scene files, with its size limit and its errors (SceneError)."""
    path = _resolve(name_or_path)
    try:
        data = load_yaml_file(path, max_bytes=_MAX_SCENE_BYTES, what="scene file")
    except YamlRefusedError as err:
        raise SceneError(str(err)) from err
    return data, path


def _translated_rock(rock: Rock, terrain: Terrain, dx_m: float, dy_m: float) -> Rock:
    """A copy of `rock` moved by (dx, dy) in the site frame and set on the ground there (+Z down)."""
    x, y = float(rock.ground_site_m[0]), float(rock.ground_site_m[1])
    z = terrain.surface_z_m(np.array([x, x + dx_m]), np.array([y, y + dy_m]))
    shift = np.array([dx_m, dy_m, float(z[1] - z[0])])
    v = rock.vertices_site_m + shift
    c = rock.center_site_m + shift
    v.setflags(write=False)
    c.setflags(write=False)
    return dataclasses.replace(rock, center_site_m=c, vertices_site_m=v)


def _solar_longitude(sn: _Fields, source: str) -> float:
    """The sun section's Ls: from `earth_date_utc` (the sol's Earth date, `tracker.sim.mars_season`) or
    given as `solar_longitude_deg`, not both (default 0)."""
    if sn.has("earth_date_utc"):
        if sn.has("solar_longitude_deg"):
            raise SceneError(f"{source}: fields sun.earth_date_utc and sun.solar_longitude_deg both set the "
                             "season; allowed: one of them")
        from tracker.sim.mars_season import solar_longitude_deg

        return solar_longitude_deg(sn.data["earth_date_utc"], what=f"{source}: field sun.earth_date_utc")
    return sn.number("solar_longitude_deg", 0.0, 0.0, 360.0)


# ----- the scene spec: every field of a scene file, read and checked, before anything is built ---------
@dataclass(frozen=True)
class TargetSpec:
    """The target rock a scene file asks for (site frame, metres).

    lookalike_offset_m : (dx, dy) of a twin of the target rock beside it (a false-match case), or None
    """

    xy_m: tuple[float, float]
    size_m: float
    height_m: float
    clearance_m: float
    albedo: float
    lookalike_offset_m: tuple[float, float] | None = None


@dataclass(frozen=True)
class RockFieldSpec:
    """The rock field a scene file asks for: the population, the rover's rock-free corridor to the
    target, and the discs no rock may overlap (the rover's start and the target's clearance first)."""

    population: RockPopulation
    corridor_half_width_m: float
    corridor_max_size_m: float
    keep_out: tuple[KeepOut, ...]


@dataclass(frozen=True)
class SceneSpec:
    """A scene file read and checked once (`parse_scene_spec`): everything `build_world` needs, and
    everything a prediction reads (the rover's start, the sun, the slope) without building terrain.

    rover : which rover's geometry the simulator flies (a `SIM_ROVERS` name)
    rover_xy_m, rover_yaw_deg : where the rover starts (site frame), its heading from north
    """

    name: str
    description: str
    source: str
    seed: int
    errors: ErrorSources
    rover: str
    rover_xy_m: tuple[float, float]
    rover_yaw_deg: float
    target: TargetSpec
    terrain: TerrainSpec
    sun: Sun
    soil: Soil
    slip: SlipParams
    rocks: RockFieldSpec

    @property
    def local_solar_time_h(self) -> float | None:
        return self.sun.local_solar_time_h


def parse_scene_spec(data: Any, *, source: str = "<scene>", default_name: str = "scene") -> SceneSpec:
    """Every field of a parsed scene YAML mapping read and checked (SceneError naming file, field and
    allowed values); nothing is built (see the shipped scenes for the fields)."""
    top = _Fields(source, "", data, _TOP)
    rs = top.sub("rover_start", _ROVER)
    rover_xy = rs.xy("position_m", (0.0, 0.0))
    rover_yaw_deg = rs.number("yaw_deg", 0.0, -360.0, 360.0)
    rover_clear_m = rs.number("clearance_m", 1.6, 0.0, 10.0)
    target = _target_spec(top.sub("target", _TARGET))
    terrain = _terrain_spec(top.sub("terrain", _TERRAIN), rover_xy, target.xy_m)
    so = top.sub("soil", _SOIL)
    sl = top.sub("slip", _SLIP)
    slip_default = SlipParams()
    rover_disc = KeepOut(rover_xy[0], rover_xy[1], rover_clear_m)
    return SceneSpec(
        name=top.text("name", default_name), description=top.text("description", ""), source=source,
        seed=top.integer("seed", None, 0, 2**31 - 1),
        # no `errors` section: the ideal simulator (unit tests); the shipped scenes all carry MER magnitudes
        errors=ErrorSources.from_mapping(top.data.get("errors"), source), rover=_rover_of(top, source),
        rover_xy_m=rover_xy, rover_yaw_deg=rover_yaw_deg, target=target, terrain=terrain,
        sun=_sun_of(top.sub("sun", _SUN), source),
        soil=Soil(albedo=so.number("albedo", 0.22, 0.02, 0.9),
                  texture_contrast=so.number("texture_contrast", 0.3, 0.0, 1.0)),
        slip=SlipParams(**{key: sl.number(key, getattr(slip_default, key), lo, hi)
                           for key, (lo, hi) in SLIP_RANGES.items()}),
        rocks=_rock_field_spec(top.sub("rocks", _ROCKS), source, rover_disc, target))


def _rover_of(top: _Fields, source: str) -> str:
    rover = top.text("rover", GENERIC_ROVER)
    if rover not in SIM_ROVERS:
        raise SceneError(f"{source}: field rover = {rover!r} is not allowed; allowed: {', '.join(SIM_ROVERS)}")
    return rover


def _target_spec(tg: _Fields) -> TargetSpec:
    size = tg.number("size_m", None, 0.02, 2.0)
    offset = None
    if tg.has("lookalike_offset_m"):
        off = tg.vector("lookalike_offset_m", 2, None, -5.0, 5.0)
        if float(np.hypot(off[0], off[1])) < size:
            raise SceneError(f"{tg.source}: field target.lookalike_offset_m = {list(off)} overlaps the target "
                             f"(allowed: at least target.size_m = {size} m from it)")
        offset = (off[0], off[1])
    return TargetSpec(xy_m=tg.xy("position_m", None), size_m=size,
                      height_m=tg.number("height_m", 0.6 * size, 0.01, 2.0),
                      clearance_m=tg.number("clearance_m", 0.6, 0.0, 10.0),
                      albedo=tg.number("albedo", 0.26, 0.02, 0.9), lookalike_offset_m=offset)


def _terrain_spec(te: _Fields, rover_xy: tuple[float, float], target_xy: tuple[float, float]) -> TerrainSpec:
    """The terrain square (centred between the rover and the target unless the file says otherwise),
    its fine region and its fractal; both the rover and the target inside it with a 2 m margin."""
    source = te.source
    size_m = te.number("size_m", 40.0, 8.0, 200.0)
    center = te.xy("center_m", (0.5 * (rover_xy[0] + target_xy[0]), 0.5 * (rover_xy[1] + target_xy[1])))
    fine_cell = te.number("fine_cell_m", 0.04, 0.01, 0.5)
    coarse_factor = te.integer("coarse_factor", 5, 1, 50)
    margin = te.number("fine_margin_m", 3.0, 0.0, 50.0)
    auto_region = (min(rover_xy[0], target_xy[0]) - margin, max(rover_xy[0], target_xy[0]) + margin,
                   min(rover_xy[1], target_xy[1]) - margin, max(rover_xy[1], target_xy[1]) + margin)
    fine_region = te.box("fine_region_m", auto_region)
    if fine_region[1] <= fine_region[0] or fine_region[3] <= fine_region[2]:
        raise SceneError(f"{source}: field terrain.fine_region_m must be (x_min, x_max, y_min, y_max) with "
                         f"min < max, got {list(fine_region)}")
    n_fine = (fine_region[1] - fine_region[0]) * (fine_region[3] - fine_region[2]) / fine_cell ** 2
    if n_fine > 1.2e6:
        raise SceneError(f"{source}: terrain.fine_region_m at fine_cell_m {fine_cell} makes {n_fine:.0f} cells; "
                         f"allowed up to 1.2e6 (shrink the region or coarsen the cell)")
    spec = TerrainSpec(
        origin_xy_m=(center[0] - 0.5 * size_m, center[1] - 0.5 * size_m), size_m=size_m, fine_cell_m=fine_cell,
        coarse_factor=coarse_factor, fine_region_m=fine_region,
        roughness_rms_m=te.number("roughness_rms_m", 0.04, 0.0, 2.0),
        spectral_exponent=te.number("spectral_exponent", 3.0, 1.0, 5.0),
        min_wavelength_m=te.number("min_wavelength_m", 0.15, 2 * fine_cell, 100.0),
        max_wavelength_m=te.number("max_wavelength_m", 12.0, 0.1, 1000.0),
        slope_deg=te.number("slope_deg", 0.0, 0.0, 35.0),
        slope_azimuth_deg=te.number("slope_azimuth_deg", 0.0, -360.0, 360.0), slope_origin_xy_m=rover_xy)
    x0, y0 = spec.origin_xy_m
    for label, (x, y) in (("rover_start.position_m", rover_xy), ("target.position_m", target_xy)):
        if not (x0 + 2 < x < x0 + size_m - 2 and y0 + 2 < y < y0 + size_m - 2):
            raise SceneError(f"{source}: field {label} = {[x, y]} is not inside the terrain square "
                             f"(x {x0:.1f}..{x0 + size_m:.1f}, y {y0:.1f}..{y0 + size_m:.1f} m, 2 m margin)")
    return spec


def _sun_of(sn: _Fields, source: str) -> Sun:
    """The sun of the file: given as azimuth/elevation, or placed by local solar time (default noon),
    latitude (default Gusev's) and season; refused below 0.5 deg elevation."""
    tau = sn.number("optical_depth", OPTICAL_DEPTH, NET_FLUX_ZENITH0_TABLE[0][0], NET_FLUX_ZENITH0_TABLE[-1][0])
    if sn.has("azimuth_deg") or sn.has("elevation_deg"):
        return Sun(azimuth_deg=sn.number("azimuth_deg", None, -360.0, 360.0) % 360.0,
                   elevation_deg=sn.number("elevation_deg", None, 0.5, 90.0), optical_depth=tau)
    sun = Sun.from_solar_time(sn.number("local_solar_time_h", 12.0, 0.0, 24.0),
                              sn.number("latitude_deg", DEFAULT_LATITUDE_DEG, -89.0, 89.0), _solar_longitude(sn, source),
                              optical_depth=tau)
    if sun.elevation_deg < 0.5:
        raise SceneError(f"{source}: field sun.local_solar_time_h puts the sun below the horizon "
                         f"(elevation {sun.elevation_deg:.1f} deg); allowed: daytime with elevation >= 0.5 deg")
    return sun


def _rock_field_spec(ro: _Fields, source: str, rover_disc: KeepOut, target: TargetSpec) -> RockFieldSpec:
    size_range = ro.vector("size_range_m", 2, (0.05, 0.6), 0.01, 3.0)
    if size_range[1] < size_range[0]:
        raise SceneError(f"{source}: field rocks.size_range_m must be [min, max] with min <= max, got {list(size_range)}")
    population = RockPopulation(ro.integer("count", 200, 0, 5000), ro.integer("far_count", 100, 0, 5000),
                                (size_range[0], size_range[1]), ro.number("size_exponent", 2.5, 0.0, 6.0))
    keep_out = [rover_disc, KeepOut(target.xy_m[0], target.xy_m[1], target.clearance_m)]
    raw_ko = ro.data.get("keep_out") or []
    if not isinstance(raw_ko, list):
        raise SceneError(f"{source}: field rocks.keep_out must be a list of {{center_m, radius_m}}, got {raw_ko!r}")
    for i, item in enumerate(raw_ko):
        f = _Fields(source, f"rocks.keep_out[{i}]", item, _KEEP_OUT)
        c = f.xy("center_m", None)
        keep_out.append(KeepOut(c[0], c[1], f.number("radius_m", None, 0.0, 100.0)))
    return RockFieldSpec(population=population,
                         corridor_half_width_m=ro.number("corridor_half_width_m", 0.8, 0.0, 20.0),
                         corridor_max_size_m=ro.number("corridor_max_size_m", 0.15, 0.0, 3.0),
                         keep_out=tuple(keep_out))


# ----- building a scene from its spec -----------------------------------------------------------------
def build_scene(data: Any, *, source: str = "<scene>", default_name: str = "scene") -> Scene:
    """Build a `Scene` from the parsed YAML mapping (`parse_scene_spec`, then `build_world`)."""
    return build_world(parse_scene_spec(data, source=source, default_name=default_name))


def build_world(spec: SceneSpec) -> Scene:
    """The simulated site of a scene spec: the terrain from the spec's seed, the target rock (and its
    look-alike twin), the rock field, and the rover settled at its start. The same spec gives the same
    world (the random draws are seeded by `spec.seed` alone)."""
    rng_terrain = np.random.default_rng([spec.seed, 1])
    rng_rocks = np.random.default_rng([spec.seed, 2])
    terrain = Terrain.generate(spec.terrain, rng_terrain)
    tg = spec.target
    target_rock = make_rock(rng_rocks, terrain, tg.xy_m[0], tg.xy_m[1], tg.size_m, tg.height_m, albedo=tg.albedo,
                            subdivisions=4)
    target = Target(p_site_m=target_rock.center_site_m, size_m=tg.size_m, height_m=tg.height_m, rock=target_rock)
    # a false-match case: a twin of the target rock (same mesh and albedo) beside it, inside its clearance
    twins = [] if tg.lookalike_offset_m is None else [_translated_rock(target_rock, terrain, *tg.lookalike_offset_m)]
    rocks = _rock_field(spec, terrain, rng_rocks, [target_rock, *twins])
    body = RoverBody()
    rover_start = body.settle(terrain, spec.rover_xy_m[0], spec.rover_xy_m[1], float(np.radians(spec.rover_yaw_deg)))
    max_slope, mean_slope = terrain.slope_stats_deg()
    return Scene(name=spec.name, description=spec.description, source=spec.source, seed=spec.seed, terrain=terrain,
                 rocks=tuple(twins + rocks), target=target, rover_start=rover_start, sun=spec.sun, slip=spec.slip,
                 soil=spec.soil, body=body, max_slope_deg=max_slope, mean_slope_deg=mean_slope, errors=spec.errors,
                 rock_population=spec.rocks.population, rover=spec.rover)


def _rock_field(spec: SceneSpec, terrain: Terrain, rng: np.random.Generator, placed: list[Rock]) -> list[Rock]:
    """The rocks of the finely meshed area (clear of the corridor to the target), then those beyond it."""
    rf, pop = spec.rocks, spec.rocks.population
    corridor = Corridor(a_xy_m=spec.rover_xy_m, b_xy_m=spec.target.xy_m, half_width_m=rf.corridor_half_width_m,
                        max_size_m=rf.corridor_max_size_m)
    fine = terrain.fine_extent_m
    near = place_rocks(rng, terrain, RockScatter(n=pop.count, region_m=fine, size_range_m=pop.size_range_m,
                                                 size_exponent=pop.size_exponent, keep_out=list(rf.keep_out),
                                                 corridors=[corridor], placed=placed))
    x0, x1, y0, y1 = terrain.extent_m
    far = place_rocks(rng, terrain, RockScatter(n=pop.far_count, region_m=(x0 + 1, x1 - 1, y0 + 1, y1 - 1),
                                                size_range_m=(max(pop.size_range_m[0], 0.1), pop.size_range_m[1]),
                                                size_exponent=pop.size_exponent, keep_out=list(rf.keep_out),
                                                exclude_region_m=fine))
    return near + far
