"""The one world of a sequence: its scene spec, read once, and the builder of the simulated world.

`scene_spec(ref)` reads a resolved scene (`sequencer.scene_ref.SceneRef`) into its typed spec once per
file and modification time: a simulator scene's `tracker.sim.scene.SceneSpec`, or for a products scene
its fields checked (`ProductsSceneRef`; the products are read only when the world is built).
`scene_world(ref)` builds that spec's `Scene` once (about a second): the validator's slope advice, the
flight rules' terrain and the dry-run take the same object. `build_world(scene, seed, overrides)` adds
the rover's rig (true vs flight cameras, PMA pointing) and makes its rovers; the dry-run, the campaigns
and the experiments all build their world here.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from sequencer.scene_ref import SceneRef, forget_scene_files, scene_yaml
from tracker.sim.scene import Scene, SceneSpec, parse_scene_spec


@dataclass(frozen=True)
class ProductsSceneRef:
    """A products scene file whose fields and product files check out (`is_products_scene`); its world
    reads the products (stereo or an XYZ map), so only `scene_world` does.

    name : the file's `name:`; ref : where it is
    """

    name: str
    ref: SceneRef


WorldSpec = SceneSpec | ProductsSceneRef


def scene_spec(ref: SceneRef) -> WorldSpec:
    """The typed spec of a resolved scene, read and checked once per file and modification time
    (SceneError naming the file and field)."""
    return _spec(dataclasses.replace(ref, text=""), *ref.key)  # one spec per file, however it is named


@functools.lru_cache(maxsize=32)
def _spec(ref: SceneRef, path: str, mtime_ns: int, size: int) -> WorldSpec:
    data = scene_yaml(ref)
    if ref.kind == "products":
        from sequencer.product_scene import is_products_scene

        is_products_scene(ref.path, ref.scope)  # raises naming the field
        assert isinstance(data, Mapping)
        return ProductsSceneRef(name=str(data.get("name", ref.path.stem)), ref=ref)
    return parse_scene_spec(data, source=path, default_name=ref.path.stem)


def scene_world(ref: SceneRef) -> Scene:
    """The simulated site of a resolved scene, built once per file and modification time (a built
    scene is frozen: sharing one is safe)."""
    return _world(dataclasses.replace(ref, text=""), *ref.key)


@functools.lru_cache(maxsize=8)
def _world(ref: SceneRef, path: str, mtime_ns: int, size: int) -> Scene:
    spec = scene_spec(ref)
    if isinstance(spec, ProductsSceneRef):
        from sequencer.product_scene import build_products_scene

        data = scene_yaml(ref)
        assert isinstance(data, Mapping)
        return build_products_scene(ref.path, data, ref.scope)
    from tracker.sim.scene import build_world as build_scene_of

    return build_scene_of(spec)


def clear_world_cache() -> None:
    """Forget the memoised scene files, specs and worlds (tests that count builds)."""
    forget_scene_files()
    _spec.cache_clear()
    _world.cache_clear()


@dataclass(frozen=True)
class WorldOverrides:
    """What a run changes in the world of its scene.

    local_solar_time_h : the sun moved to this local true solar time (a sequence's `local_solar_time`)
    renderer : a renderer of this scene to reuse (its ray-casting structure costs seconds to build)
    visual_odometry : the rover's visual odometry model instead of the scene's (a campaign's drawn error)
    gyro_bias_rad_per_m : the wheel odometry + IMU's gyro drift instead of the scene's
    """

    local_solar_time_h: float | None = None
    renderer: Any = None
    visual_odometry: Any = None
    gyro_bias_rad_per_m: float | None = None


@dataclass
class SimWorld:
    """A scene with a rover's rig: the world renders through the TRUE cameras at the TRUE head angles,
    the tracker is given the flight models at the commanded angles (`tracker.sim.error_sources`).

    seed : the rover's seed (its calibration draw, pointing errors, slip and estimator noise)
    """

    scene: Any
    rig: Any
    seed: int
    overrides: WorldOverrides

    @property
    def renderer(self) -> Any:
        return self.rig.renderer

    @property
    def flight_mast(self) -> Any:
        return self.rig.flight_mast

    def make_rover(self) -> Any:
        """A rover at the scene's start, with the scene's error sources (image visual odometry and
        the stereo height map from this rig when the scene asks for them) and the overrides'."""
        from tracker.sim.estimators import WheelOdometryImu
        from tracker.sim.rig import rover_error_options
        from tracker.sim.rover import RoverSim

        options = rover_error_options(self.scene.errors, self.rig)
        o = self.overrides
        if o.visual_odometry is not None:
            options = dataclasses.replace(options, visual_odometry=o.visual_odometry)
        if o.gyro_bias_rad_per_m is not None:  # the drawn gyro drift, on the scene's attitude noise
            wheel = options.wheel_odometry or WheelOdometryImu()
            options = dataclasses.replace(options, wheel_odometry=dataclasses.replace(
                wheel, gyro_bias_rad_per_m=o.gyro_bias_rad_per_m))
        return RoverSim.from_scene(self.scene, seed=self.seed, options=options)


def build_world(scene: Scene | SceneRef, seed: int, overrides: WorldOverrides | None = None) -> SimWorld:
    """The world a run flies in: the scene (a resolved reference's memoised one, or a scene given), the
    sun moved when the overrides say so, and the rig of rover `seed`."""
    from tracker.sim.rig import SimRig

    o = overrides or WorldOverrides()
    world = scene_world(scene) if isinstance(scene, SceneRef) else scene
    if o.local_solar_time_h is not None and hasattr(world, "with_local_solar_time"):
        world = world.with_local_solar_time(o.local_solar_time_h)
    rig = SimRig.build(world, seed, renderer=o.renderer)
    return SimWorld(scene=world, rig=rig, seed=int(seed), overrides=o)
