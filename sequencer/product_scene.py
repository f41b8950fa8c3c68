"""Scene files whose world is built from downlinked products (`products: {left, right}` or `{left, xyz}`).

The sequencer resolves them (`sequencer.scene_ref.resolve_scene` names them kind "products"; it may read
PDS products through ground/ and build worlds in tracker/sim/, which may not read products itself);
`sequencer.world.scene_world` builds their world here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sequencer.dictionary import describe_value
from sequencer.issues import field_name
from sequencer.scene_ref import OWN_FOLDER, ReadScope, shown_reference
from tracker.errors import ProductError, SceneError
from tracker.frames import UnknownPose
from tracker.mars import DEFAULT_LATITUDE_DEG
from tracker.sim.scene import Scene, Sun
from tracker.support.safe_yaml import YamlRefusedError, load_yaml_file

_TOP = ("format_version", "name", "description", "seed", "products", "target", "sun")
_PRODUCTS = ("left", "right", "xyz")
_SUN = ("latitude_deg", "solar_longitude_deg", "optical_depth")
_TARGET = ("position_m", "size_m")
_MAX_SCENE_BYTES = 1 << 20


def products_yaml(path: Path) -> Mapping[str, Any] | None:
    """The parsed YAML when `path` is a products scene file, else None (not a file, or no `products:`)."""
    if path.suffix.lower() not in (".yaml", ".yml") or not path.is_file():
        return None
    try:  # the guarded reader: size before reading, then nesting depth, aliases and dates
        data = load_yaml_file(path, max_bytes=_MAX_SCENE_BYTES, what="scene file")
    except YamlRefusedError as err:
        raise SceneError(f"{path}: not a valid YAML scene file: {err}") from err
    if isinstance(data, Mapping) and "products" in data:
        return data
    return None


def is_products_scene(scene_ref: str | Path, scope: ReadScope = OWN_FOLDER) -> bool:
    """True for a products scene file whose fields and product files check out (without reading the
    products: validation stays fast); raises `SceneError` naming the field otherwise. False for others."""
    path = Path(scene_ref)
    data = products_yaml(path)
    if data is None:
        return False
    _check_fields(path, data)
    for key, value in data["products"].items():
        found = _path(path, f"products.{key}", value, scope)
        try:
            exists = found.is_file()
        except OSError as err:  # a name too long for the file system, ...: no such file either
            raise SceneError(f"{path}: field products.{key}: {shown_reference(value)} cannot be opened "
                             f"({err.strerror or type(err).__name__})") from err
        if not exists:
            raise SceneError(f"{path}: field products.{key}: no such file {shown_reference(found)}")
    return True


def _check_fields(path: Path, data: Mapping[str, Any]) -> None:
    unknown = sorted(map(str, set(data) - set(_TOP)))
    if unknown:
        raise SceneError(f"{path}: unknown field {field_name(unknown[0])}; allowed: {', '.join(_TOP)}")
    if data.get("format_version") != 1:
        raise SceneError(f"{path}: field format_version = {data.get('format_version')!r}; allowed: 1")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise SceneError(f"{path}: field name must be a non-empty text")
    prods = data["products"]
    if not isinstance(prods, Mapping) or "left" not in prods:
        raise SceneError(f"{path}: field products must be {{left, right}} or {{left, xyz}}")
    extra = sorted(map(str, set(prods) - set(_PRODUCTS)))
    if extra:
        raise SceneError(f"{path}: unknown field products.{field_name(extra[0])}; allowed: "
                         f"{', '.join(_PRODUCTS)}")
    if ("right" in prods) == ("xyz" in prods):
        raise SceneError(f"{path}: field products needs exactly one of right (stereo from the pair) or xyz "
                         "(an XYZ RDR registered to the left image)")


def _path(base: Path, where: str, value: Any, scope: ReadScope) -> Path:
    if not isinstance(value, str) or not value:
        raise SceneError(f"{base}: field {where} must be a file path (relative to the scene file), got "
                         f"{shown_reference(value)}")
    return scope.contain(value, base.parent, where=f"{base}: field {where}", error=SceneError)


def _number(base: Path, where: str, value: Any, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not lo <= float(value) <= hi:
        raise SceneError(f"{base}: field {where} = {describe_value(value)}; allowed: a number in {lo}..{hi}")
    return float(value)


@dataclass(frozen=True, eq=False)
class ProductsSceneSpec:
    """What a products scene file gives the world builder, read and checked (`products_scene_spec`).

    xyz_site_m : (h, w, 3) float32 site-frame points, valid : (h, w) bool, registered to `left`
    sun : the sun at the left image's time; target_xy_m : site (x, y) or None (the image centre)
    """

    name: str
    source: str
    left: Any = field(repr=False)
    xyz_site_m: np.ndarray = field(repr=False)
    valid: np.ndarray = field(repr=False)
    sun: Sun
    target_xy_m: tuple[float, float] | None
    target_size_m: float
    seed: int


def build_products_scene(path: Path, data: Mapping[str, Any], scope: ReadScope = OWN_FOLDER) -> Scene:
    """A `ProductScene` from a products scene file's mapping (see the module docstring)."""
    from tracker.sim.product_world import ProductWorldSpec, product_scene

    spec = products_scene_spec(path, data, scope)
    left = spec.left
    return product_scene(ProductWorldSpec(
        xyz_site_m=spec.xyz_site_m, valid=spec.valid, left_image=left.image, left_camera=left.camera,
        T_site_rover=left.T_site_rover, name=spec.name, source=spec.source, sun=spec.sun,
        target_xy_m=spec.target_xy_m, target_size_m=spec.target_size_m, seed=spec.seed))


def products_scene_spec(path: Path, data: Mapping[str, Any], scope: ReadScope = OWN_FOLDER) -> ProductsSceneSpec:
    """Every field of a products scene file read and checked, and its products read (the stereo run or
    the XYZ map checked against the left image): all but building the world. Raises `SceneError`
    naming the field."""
    _check_fields(path, data)
    left, xyz_site, valid = _read_products(path, data["products"], scope)
    sun = _sun_of(path, data.get("sun") or {}, left)
    txy, size = _target_of(path, data.get("target") or {})
    seed = int(_number(path, "seed", data.get("seed", 0), 0, 2**31 - 1))
    return ProductsSceneSpec(name=str(data["name"]), source=str(path), left=left, xyz_site_m=xyz_site, valid=valid,
                             sun=sun, target_xy_m=txy, target_size_m=size, seed=seed)


def _read_products(path: Path, prods: Mapping[str, Any], scope: ReadScope) -> tuple[Any, np.ndarray, np.ndarray]:
    """(left product, site-frame points, valid mask) of `products:`: stereo of the pair, or the XYZ RDR
    checked against the left image (the same observation, points the camera can have measured)."""
    from ground.products import read_product
    from ground.terrain import stereo_of_pair
    from ground.terrain_products import checked_xyz_for, read_terrain_product

    def read(key: str, reader: Any) -> Any:
        try:
            return reader(_path(path, f"products.{key}", prods[key], scope))
        except ProductError as err:
            raise SceneError(f"{path}: field products.{key}: {err}") from err

    left = read("left", read_product)
    if isinstance(left.T_site_rover, UnknownPose):  # a Perseverance raw-image record
        raise SceneError(f"{path}: field products.left: {left.path} gives no rover attitude, and a world is "
                         "built in the site frame; allowed: products whose labels carry the rover's pose "
                         "(MER and Curiosity PDS3)")
    try:
        if "right" in prods:
            res = stereo_of_pair(left, read("right", read_product))
            return left, res.xyz_in(left.T_site_rover), res.valid
        xyz_site, valid = checked_xyz_for(left, read("xyz", read_terrain_product))
        return left, xyz_site, valid
    except ProductError as err:
        raise SceneError(f"{path}: {err}") from err


def _sun_of(path: Path, sun_cfg: Any, left: Any) -> Sun:
    """The sun of the left image's time: the file's `sun:` fields, else the product's latitude (its
    label's, else its rover's landing site; Gusev's when it names no rover), season and sky."""
    from tracker.daylight import NET_FLUX_ZENITH0_TABLE, OPTICAL_DEPTH
    from tracker.solar_time import local_solar_time_hours

    if not isinstance(sun_cfg, Mapping):
        raise SceneError(f"{path}: field sun must be a mapping {{{', '.join(_SUN)}}}")
    unknown = sorted(map(str, set(sun_cfg) - set(_SUN)))
    if unknown:
        raise SceneError(f"{path}: unknown field sun.{field_name(unknown[0])}; allowed: {', '.join(_SUN)}")
    site_lat = left.site_latitude_deg if left.site_latitude_deg is not None else DEFAULT_LATITUDE_DEG
    lat = _number(path, "sun.latitude_deg", sun_cfg.get("latitude_deg", site_lat), -89.0, 89.0)
    ls_label = left.label.get("SOLAR_LONGITUDE") if hasattr(left.label, "get") else None
    ls = _number(path, "sun.solar_longitude_deg", sun_cfg.get("solar_longitude_deg", ls_label or 0.0), 0.0, 360.0)
    if left.local_true_solar_time is None:
        raise SceneError(f"{path}: the left product has no LOCAL_TRUE_SOLAR_TIME: the sun of its image is unknown")
    lst_h = local_solar_time_hours(left.local_true_solar_time, what="LOCAL_TRUE_SOLAR_TIME", error=SceneError)
    # the sky: the file's, else the product's own (a simulated label's), else the default sky
    tau = _number(path, "sun.optical_depth", sun_cfg.get("optical_depth", left.sky_optical_depth or OPTICAL_DEPTH),
                  NET_FLUX_ZENITH0_TABLE[0][0], NET_FLUX_ZENITH0_TABLE[-1][0])
    return Sun.from_solar_time(lst_h, lat, ls, optical_depth=tau)


def _target_of(path: Path, tgt: Any) -> tuple[tuple[float, float] | None, float]:
    """(site (x, y) or None: the image centre, size) of `target:`."""
    if not isinstance(tgt, Mapping):
        raise SceneError(f"{path}: field target must be a mapping {{position_m: [x, y], size_m}}")
    unknown = sorted(map(str, set(tgt) - set(_TARGET)))
    if unknown:  # a misspelt key would leave the default target in silence
        raise SceneError(f"{path}: unknown field target.{field_name(unknown[0])}; allowed: {', '.join(_TARGET)}")
    txy = None
    if "position_m" in tgt:
        pos = tgt["position_m"]
        if not isinstance(pos, list) or len(pos) != 2:
            raise SceneError(f"{path}: field target.position_m must be [x, y] metres (site frame), got "
                             f"{describe_value(pos)}")
        txy = (_number(path, "target.position_m[0]", pos[0], -1e4, 1e4),
               _number(path, "target.position_m[1]", pos[1], -1e4, 1e4))
    return txy, _number(path, "target.size_m", tgt.get("size_m", 0.2), 0.02, 2.0)
