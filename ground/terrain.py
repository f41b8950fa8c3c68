"""Terrain from the downlink: a Navcam stereo pair of products -> an XYZ RDR (MER's, or MSL's XYZ and range
RDRs for a Curiosity pair) + textured mesh (site frame; the rover frame for a product that gives no rover attitude).

Checks that two products make a pair (same rover, same ROVER_MOTION_COUNTER, left and right eyes, same
time), runs the onboard dense stereo (tracker/dense_stereo.py) through their label camera models, and
writes the XYZ map registered to the left image and a binary glTF mesh textured with the left image.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ground import msl_products
from ground.designate_pair import terrain_disparities
from ground.m2020_products import SOURCE_FORMAT as M2020_SOURCE_FORMAT
from ground.msl_xyz_writer import MslTerrainFiles, write_msl_terrain
from ground.product_ids import product_file_stem
from ground.products import NavcamProduct, label_clock_s, label_motion_counter
from tracker.dense_stereo import DenseStereoParams, DenseStereoResult, dense_stereo
from tracker.errors import ProductError, TrackingError
from tracker.frames import Pose, UnknownPose
from tracker.mars import rover
from tracker.sim.product_world import PixelGridMesh, pixel_grid_mesh
from tracker.sim.xyz_writer import RegisteredImage, write_terrain_product
from tracker.support.atomic_file import atomic_write_bytes
from tracker.support.output_paths import check_output_folder, output_file

#: two eyes of one stereo observation are shuttered together; MER labels give the clock to 1/256 s
SAME_TIME_TOLERANCE_S = 1.0
MESH_STEP_PX = 2
ProgressFn = Callable[[str, int, int], None]


class PairError(ProductError):
    """Two products that are not the left and right images of one stereo observation."""


def _label_value(product: NavcamProduct, key: str) -> object:
    return product.label.get(key) if hasattr(product.label, "get") else None


def rover_motion_counter(product: NavcamProduct) -> tuple[int, ...]:
    """The product's ROVER_MOTION_COUNTER, checked (`label_motion_counter`); () when it has none."""
    return label_motion_counter(product.label, product.path)


def _clock_s(product: NavcamProduct) -> float | None:
    return label_clock_s(product.label, "SPACECRAFT_CLOCK_START_COUNT", product.path)


def check_pair(left: NavcamProduct, right: NavcamProduct) -> None:
    """Refuse two products that are not one stereo observation, naming the first mismatch."""
    names = f"{left.path.name} and {right.path.name}"
    lh = str(_label_value(left, "INSTRUMENT_HOST_ID") or "").upper()
    rh = str(_label_value(right, "INSTRUMENT_HOST_ID") or "").upper()
    if lh != rh:
        raise PairError(f"{names} are not a pair: INSTRUMENT_HOST_ID {lh or '(missing)'} vs {rh or '(missing)'} "
                        "(two rovers)")
    lr, rr = rover_motion_counter(left), rover_motion_counter(right)
    if lr != rr:
        raise PairError(f"{names} are not a pair: ROVER_MOTION_COUNTER {lr} vs {rr} (the rover or its mast moved "
                        "between them)")
    if left.frame_id.upper() != "LEFT" or right.frame_id.upper() != "RIGHT":
        raise PairError(f"{names} are not a pair: FRAME_ID {left.frame_id or '(missing)'} and "
                        f"{right.frame_id or '(missing)'}; allowed: LEFT then RIGHT")
    if msl_products.is_msl_label(left.label):  # and one camera pair of one string (NAV_LEFT_B, NAV_RIGHT_B)
        try:
            msl_products.check_instrument_pair(left, right)
        except ProductError as err:
            raise PairError(str(err)) from err
    lc, rc = _clock_s(left), _clock_s(right)
    if lc is not None and rc is not None:
        if abs(lc - rc) > SAME_TIME_TOLERANCE_S:
            raise PairError(f"{names} are not a pair: SPACECRAFT_CLOCK_START_COUNT {lc} vs {rc} "
                            f"({abs(lc - rc):.1f} s apart; allowed {SAME_TIME_TOLERANCE_S} s)")
    elif (left.sol, left.local_true_solar_time) != (right.sol, right.local_true_solar_time):
        raise PairError(f"{names} are not a pair: taken at sol {left.sol} {left.local_true_solar_time} and sol "
                        f"{right.sol} {right.local_true_solar_time} (PLANET_DAY_NUMBER, LOCAL_TRUE_SOLAR_TIME)")
    if left.image.shape != right.image.shape:
        raise PairError(f"{names} are not a pair: {left.samples} x {left.lines} px vs {right.samples} x "
                        f"{right.lines} px")


def output_stem(product: NavcamProduct) -> str:
    """The stem of the files made from `product`: its checked PRODUCT_ID (`product_file_stem`), or for an
    image whose sidecar names none, its file's stem made safe."""
    labelled = product.source_format == "PDS3" or "product_id" in product.label
    return product_file_stem(product.product_id, product.path, labelled=labelled)


def registered_image(left: NavcamProduct) -> RegisteredImage:
    """What the XYZ RDR copies from its left image: ids, time, pose, its stored pixels' model (rover frame)."""
    rmc = rover_motion_counter(left) or (1, 0, 0, 0, 0)
    full = left.camera  # XYZ labels carry the model in the rover frame, as the EDRs do: the reader's move of it
    # a Perseverance raw-image record names no host: its reader's source format says which rover it is
    default_host = "M2020" if left.source_format == M2020_SOURCE_FORMAT else "MER2"
    host = str(_label_value(left, "INSTRUMENT_HOST_ID") or default_host).upper()
    return RegisteredImage(product_id=output_stem(left).upper(), instrument_host_id=host,
                           frame_id=left.frame_id or "LEFT", sol=left.sol,
                           local_true_solar_time=left.local_true_solar_time, rover_motion_counter=rmc,
                           T_site_rover=left.T_site_rover, camera=full,
                           first_line_sample=left.first_line_sample, first_line=left.first_line)


@dataclass(frozen=True)
class TerrainOutputs:
    """What `build_terrain` wrote and measured.

    xyz_path, mesh_path : the XYZ RDR and the .glb mesh; frame : the XYZ map's frame (SITE_FRAME, or ROVER_FRAME
        when the left product gives no rover attitude)
    valid_fraction : reconstructed share of the left image's pixels; vertices, faces : mesh size
    rover : Opportunity or Spirit (from INSTRUMENT_HOST_ID)
    range_path : a Curiosity pair's range RDR (its `.LBL` beside it, as beside the XYZ RDR), None for MER's
    """

    xyz_path: Path
    mesh_path: Path
    frame: str
    valid_fraction: float
    vertices: int
    faces: int
    rover: str
    range_path: Path | None = None


def stereo_of_pair(left: NavcamProduct, right: NavcamProduct, *, params: DenseStereoParams | None = None,
                   progress: ProgressFn | None = None) -> DenseStereoResult:
    """Dense stereo of a checked pair, in the rover frame of the left label."""
    check_pair(left, right)
    if params is None:  # the search reaches the pair's nearest ground (`terrain_disparities`)
        default = DenseStereoParams()
        params = dataclasses.replace(default, num_disparities=terrain_disparities(left, right, default.num_disparities))
    try:
        return dense_stereo(left.image, right.image, left.camera, right.camera, params=params, progress=progress)
    except TrackingError as err:  # two cameras that make no stereo pair (no baseline, eyes swapped): name them
        raise PairError(f"{left.path.name} and {right.path.name}: GEOMETRIC_CAMERA_MODEL: {err}") from err


def textured_trimesh(mesh: PixelGridMesh, image: np.ndarray) -> Any:
    """A trimesh.Trimesh of the mesh textured with the (left) image, stretched to 8 bits (grey)."""
    import trimesh
    from PIL import Image

    img = np.asarray(image, dtype=np.float32)
    lo, hi = np.percentile(img, (0.5, 99.5))
    u8 = np.clip((img - lo) * (255.0 / max(float(hi - lo), 1e-6)), 0, 255).astype(np.uint8)
    h, w = u8.shape
    material = trimesh.visual.material.SimpleMaterial(image=Image.fromarray(u8, mode="L"))
    visual = trimesh.visual.TextureVisuals(uv=mesh.uv(w, h), material=material)
    return trimesh.Trimesh(mesh.vertices_m, mesh.faces, visual=visual, process=False)


def textured_mesh_glb(mesh: PixelGridMesh, image: np.ndarray) -> bytes:
    """A binary glTF of the mesh textured with the (left) image, stretched to 8 bits."""
    blob = textured_trimesh(mesh, image).export(file_type="glb")
    if not isinstance(blob, bytes):
        raise ProductError(f"trimesh exported the mesh as {type(blob).__name__}, not glb bytes")
    return blob


def build_terrain(left: NavcamProduct, right: NavcamProduct, out_dir: str | Path, *,
                  params: DenseStereoParams | None = None, mesh_step_px: int = MESH_STEP_PX,
                  progress: ProgressFn | None = None) -> TerrainOutputs:
    """Stereo -> `<left id>_xyz.img` (XYZ RDR) and `<left id>_mesh.glb` in out_dir, both in the site
    frame (the rover frame when the left product gives no rover attitude).

    The names and the folder are checked before the stereo runs: a hostile PRODUCT_ID or a file where
    the folder should be is refused at once, and both files are proven to lie inside `out_dir`."""
    out = check_output_folder(out_dir, error=ProductError)
    stem = output_stem(left)
    # a Curiosity pair's maps are MSL XYZ and range RDRs (`ground.msl_xyz_writer`), MER's a MER XYZ RDR
    msl = MslTerrainFiles.in_folder(out, left) if msl_products.is_msl_label(left.label) else None
    xyz_path = msl.xyz_img if msl is not None else output_file(out, f"{stem}_xyz.img", error=ProductError)
    mesh_path = output_file(out, f"{stem}_mesh.glb", error=ProductError)
    reg = registered_image(left)
    res = stereo_of_pair(left, right, params=params, progress=progress)
    T_site_rover: Pose = left.T_site_rover
    # a product without a rover attitude (a Perseverance raw-image record) gives its terrain in the rover
    # frame, the frame its camera model is in: no site-frame point is made from a guessed attitude
    frame = "ROVER_FRAME" if isinstance(T_site_rover, UnknownPose) else "SITE_FRAME"
    T_out = Pose.identity() if frame == "ROVER_FRAME" else T_site_rover
    xyz_out = res.xyz_in(T_out)
    if msl is not None:
        write_msl_terrain(msl, left, right, xyz_out, res.valid)
    else:
        write_terrain_product(xyz_path, xyz_out, derived_type="XYZ_MAP", frame=frame, registered_to=reg)
    mesh = pixel_grid_mesh(xyz_out, res.valid, T_out.apply(left.camera.C), step_px=mesh_step_px)
    try:
        atomic_write_bytes(mesh_path, textured_mesh_glb(mesh, left.image))
    except OSError as err:
        raise ProductError(f"{mesh_path}: cannot write the mesh: {err}") from err
    if progress is not None:
        progress("write", 1, 1)
    host = reg.instrument_host_id
    return TerrainOutputs(xyz_path=xyz_path, mesh_path=mesh_path, frame=frame,
                          valid_fraction=res.valid_fraction, vertices=len(mesh.vertices_m), faces=len(mesh.faces),
                          rover=getattr(rover(host), "name", host),
                          range_path=None if msl is None else msl.range_img)


def range_relative_errors(xyz_m: np.ndarray, valid: np.ndarray, truth_m: np.ndarray, truth_valid: np.ndarray,
                          origin_m: np.ndarray) -> np.ndarray:
    """|p - p_true| / |p_true - origin| over pixels valid in both maps (same frame): the issue's XYZ error."""
    both = valid & truth_valid
    rng = np.linalg.norm(truth_m[both].astype(np.float64) - origin_m, axis=-1)
    err = np.linalg.norm(xyz_m[both].astype(np.float64) - truth_m[both], axis=-1)
    return err / np.maximum(rng, 1e-9)

