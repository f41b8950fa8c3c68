"""The only place the web UI calls into ground, sequencer and tracker: a thin adapter over their APIs.

Every part is imported directly: a missing part of the tool is an error when the server starts, never
a panel that quietly shows less.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ground.designate import Designation, advise_pick, designate_pixel
from ground.products import NavcamProduct, read_product, with_sky_optical_depth
from ground.scene_products import scene_initial_pair
from sequencer import dryrun
from sequencer.dictionary import CommandDef, Dictionary
from sequencer.dictionary import load_dictionary as _load_dictionary
from sequencer.export import export_text
from sequencer.fprime import load_fprime_seq
from sequencer.issues import Issue
from sequencer.product_scene import is_products_scene
from sequencer.scene_ref import ReadScope, is_file_reference, resolve_scene, sequence_scene
from sequencer.sequence import Sequence as SequenceDoc
from sequencer.sequence import load_sequence
from sequencer.sequence import sequence_from_dict as _sequence_from_dict
from sequencer.timeline import Timeline, sequence_timeline
from sequencer.validate import analyse_sequence as validation_of
from sequencer.world import scene_world
from sequencer.yamlio import dump_yaml
from tracker.camera import CameraModel
from tracker.errors import VttError
from tracker.frames import Pose
from tracker.mast import NavcamMast
from tracker.sim.scene import Scene, list_scenes
from tracker.support.cli_output import to_jsonable

ProgressFn = Callable[[float, str], None]


class BackendUnavailable(VttError):
    """What the UI asked for cannot be done with what is open (say, a pick on an image that is not a
    product): the message says why, and the panels show it instead of numbers."""


# ----- images --------------------------------------------------------------------------------------
@dataclass
class ImageProduct:
    """A Navcam image as the UI holds it (the full-depth data stay here, on the server).

    image : (lines, samples) uint16 or float, as read
    camera : CameraModel in the rover frame, for the stored pixels
    T_site_rover : the rover pose the product was taken at
    pma_az_rad, pma_el_rad : PMA pointing, None when the label lacks it
    source : the `ground.products.NavcamProduct` behind it (None for an image that is not a product)
    """

    name: str
    eye: str
    image: np.ndarray
    camera: CameraModel
    T_site_rover: Pose
    pma_az_rad: float | None
    pma_el_rad: float | None
    path: str | None = None
    source: Any = None

    @property
    def width_px(self) -> int:
        return int(self.image.shape[1])

    @property
    def height_px(self) -> int:
        return int(self.image.shape[0])

    def summary(self) -> dict[str, Any]:
        return {
            "name": self.name, "eye": self.eye, "size_px": [self.width_px, self.height_px],
            "camera": self.camera.model_type, "path": self.path,
            "pma_az_deg": None if self.pma_az_rad is None else float(np.degrees(self.pma_az_rad)),
            "pma_el_deg": None if self.pma_el_rad is None else float(np.degrees(self.pma_el_rad)),
            "rover_site_m": [float(v) for v in self.T_site_rover.translation_m],
        }


def _from_navcam_product(product: NavcamProduct, eye: str) -> ImageProduct:
    return ImageProduct(
        name=str(product.product_id or Path(str(product.path)).name), eye=eye,
        image=np.asarray(product.image), camera=product.camera, T_site_rover=product.T_site_rover,
        pma_az_rad=product.pma_az_rad, pma_el_rad=product.pma_el_rad, path=str(product.path), source=product)


def read_product_file(path: str | Path, eye: str = "left") -> ImageProduct:
    """A product file through `ground.products.read_product`."""
    return _from_navcam_product(read_product(Path(path)), eye)


def scene_pair(scene_name: str, out_dir: Path) -> tuple[ImageProduct, ImageProduct, str]:
    """The scene's initial full-frame stereo pair, as PDS products, plus a note on how it was made."""
    left, right = scene_initial_pair(scene_name, Path(out_dir))
    return _from_navcam_product(left, "left"), _from_navcam_product(right, "right"), \
        "ground.scene_products.scene_initial_pair"


# ----- designation ---------------------------------------------------------------------------------
def _left_under_sky(left: ImageProduct, optical_depth: float | None) -> ImageProduct:
    """The left product, under the sky optical depth the planner gives for the sol (for the advisor's
    shadow limit; MER labels carry none), or as read when None. An optical depth outside the skylight
    table is refused with the allowed range."""
    if left.source is None:
        raise BackendUnavailable(f"designation needs a product: the left image {left.name} is not one")
    if optical_depth is None:
        return left
    return dataclasses.replace(left, source=with_sky_optical_depth(left.source, optical_depth, "sky optical depth"))


def designate(left: ImageProduct, right: ImageProduct | None, pixel_xy: tuple[float, float], *,
              range_m: float | None = None, local_solar_time_h: float | None = None,
              optical_depth: float | None = None) -> dict[str, Any]:
    """A pick through `ground.designate.designate_pixel`: stereo with a right product, else the given
    range or the ground plane. `local_solar_time_h` is the planned time of the VTT run (for the
    advisor's shadow check); None uses the image's own time. `optical_depth`: the sol's sky, None the
    product's own (or the default sky when it gives none)."""
    left = _left_under_sky(left, optical_depth)
    right_src = None if right is None else right.source
    pixel = (float(pixel_xy[0]), float(pixel_xy[1]))
    d = designate_pixel(left.source, right_src, pixel, range_m=range_m, local_solar_time_h=local_solar_time_h)
    return to_jsonable(d.to_dict())


@dataclass
class RangedPick:
    """A designation without its advisories yet: shown at once, then completed by `advise`."""

    designation: Designation
    left: ImageProduct
    right: ImageProduct | None
    local_solar_time_h: float | None

    def to_dict(self) -> dict[str, Any]:
        d = to_jsonable(self.designation.to_dict())
        d["advisories"] = None  # not checked yet
        return d


def designate_range(left: ImageProduct, right: ImageProduct | None, pixel_xy: tuple[float, float], *,
                    range_m: float | None = None, local_solar_time_h: float | None = None,
                    optical_depth: float | None = None) -> RangedPick:
    """`designate` without the advisories (a fifth of the time): the range and 3D target first."""
    left = _left_under_sky(left, optical_depth)
    right_src = None if right is None else right.source
    pixel = (float(pixel_xy[0]), float(pixel_xy[1]))
    d = designate_pixel(left.source, right_src, pixel, range_m=range_m, local_solar_time_h=local_solar_time_h,
                        advise=False)
    return RangedPick(d, left, right, local_solar_time_h)


def advise(ranged: RangedPick) -> dict[str, Any]:
    """The full designation of `designate` (advisories included) from a `designate_range` result: the
    answer `vtt designate` gives (`ground.designate.advise_pick`)."""
    assert ranged.left.source is not None
    d = advise_pick(ranged.designation, ranged.left.source, None if ranged.right is None else ranged.right.source,
                    local_solar_time_h=ranged.local_solar_time_h)
    return to_jsonable(d.to_dict())


# ----- the simulated world -------------------------------------------------------------------------
def load_scene(name: str) -> Scene:
    """The world of a built-in scene name, or of a scene file given on the command line: the sequencer's
    one resolver and its memoised build (`sequencer.world.scene_world`), the very world a dry-run in
    that scene flies."""
    given = frozenset({Path(name)}) if is_file_reference(name) else frozenset()
    return scene_world(resolve_scene(name, None, ReadScope(files=given)))


def navcam_mast(scene: Any = None) -> NavcamMast:
    """The flight Navcam mast the simulator flies on `scene` (its `rover:`: Opportunity's measured mast
    for MER1); the generic MER-like mast for no scene or a world without a rover."""
    from tracker.sim.scene import scene_rover

    return NavcamMast() if scene is None else scene_rover(scene)[1]


# ----- the sequencer -------------------------------------------------------------------------------
def load_dictionary() -> Dictionary:
    return _load_dictionary()


def dictionary_commands(dictionary: Dictionary) -> list[CommandDef]:
    """The dictionary's `CommandDef`s in dictionary order."""
    return list(dictionary)


def command_def(dictionary: Dictionary, mnemonic: str) -> CommandDef:
    """The command's definition; an unknown mnemonic raises."""
    found = dictionary.get(mnemonic)
    if found is None:
        raise VttError(f"command {mnemonic!r} is not in the dictionary")
    return found


def command_mnemonic(cdef: CommandDef) -> str:
    return cdef.mnemonic


def sequence_from_dict(doc: Mapping[str, Any], *, source: str = "<draft>") -> tuple[SequenceDoc | None, list[Issue]]:
    """(Sequence or None, parse issues) of a plain document (the web UI's drafts)."""
    result = _sequence_from_dict(dict(doc), path=source)
    return result.sequence, list(result.issues)


def validate(doc: Mapping[str, Any], dictionary: Dictionary, *, source: str = "<draft>",
             check_scene: bool = False, workspace: Any = None, allowed_products: Collection[Path] = ()) -> list[Issue]:
    """Every issue of a sequence document: parse issues, then `sequencer.validate.analyse_sequence`.

    `check_scene=False` (as you type) skips looking up the scene and loading it for the slope advice,
    which takes a second. With a `workspace`, the scene is looked up as the browser's dry-run will
    (`read_scope`: in the workspace, its products there or among `allowed_products`).
    """
    seq, issues = sequence_from_dict(doc, source=source)
    if seq is not None:
        scope = read_scope(workspace, allowed_products) if workspace is not None else ReadScope()
        issues = issues + list(validation_of(seq, dictionary, check_scene=check_scene, scope=scope).issues)
    return issues


def timeline_of(doc: Mapping[str, Any], dictionary: Dictionary, *, source: str = "<draft>") -> Timeline | None:
    """The predicted timeline of a sequence document (`sequencer.timeline.sequence_timeline`), None
    when it does not parse (its parse issues are the validation's to show)."""
    seq, _ = sequence_from_dict(doc, source=source)
    return None if seq is None else sequence_timeline(seq, dictionary)


def analyse_sequence(doc: Mapping[str, Any], dictionary: Dictionary, *, source: str = "<draft>",
                     scope: ReadScope | None = None) -> tuple[SequenceDoc | None, list[Issue], Timeline | None]:
    """(sequence, every issue, predicted timeline) of a sequence document, parsed once and validated
    once (as you type, `check_scene=False`); the timeline is the one the flight rules were checked on
    (computed only when errors stopped them). `scope`: the workspace's (`read_scope`)."""
    seq, issues = sequence_from_dict(doc, source=source)
    if seq is None:
        return None, issues, None
    within = scope if scope is not None else ReadScope()
    found = validation_of(seq, dictionary, check_scene=False, scope=within)
    timeline = found.timeline if found.timeline is not None else _timeline_or_none(seq, dictionary, within)
    return seq, issues + list(found.issues), timeline


def _timeline_or_none(seq: SequenceDoc, dictionary: Dictionary, scope: ReadScope) -> Timeline | None:
    try:
        return sequence_timeline(seq, dictionary, scope=scope)
    except VttError:  # a scene file that is no scene: the issues say so
        return None


def issue_is_error(issue: Issue) -> bool:
    return str(issue.severity).lower() == "error"


def export_sequence(doc: Mapping[str, Any], fmt: str, dictionary: Dictionary) -> bytes:
    """The draft as file bytes, "yaml" (canonical sequence file) or "seq" (F Prime text), through
    `sequencer.export.export_text`, which refuses a sequence with errors."""
    seq, issues = sequence_from_dict(doc)
    if seq is None:
        raise VttError("the draft cannot be parsed: " + "; ".join(str(i) for i in issues))
    try:
        return export_text(seq, fmt, dictionary).encode("utf-8")
    except ValueError as err:  # an unknown format
        raise VttError(str(err)) from err


def load_sequence_bytes(name: str, content: bytes, dictionary: Dictionary) -> tuple[dict[str, Any] | None, list[Issue]]:
    """A sequence file's document and its load issues: YAML/JSON through
    `sequencer.sequence.load_sequence`, F Prime `.seq` through `sequencer.fprime.load_fprime_seq`."""
    if name.lower().endswith(".seq"):
        result = load_fprime_seq(content, dictionary, path=name)
    else:
        result = load_sequence(content, path=name)
    seq = result.sequence
    return (None if seq is None else seq.to_dict()), list(result.issues)


def yaml_text(doc: Mapping[str, Any]) -> str:
    """A sequence or plan document as YAML text in the sequencer's own layout, with errors or not
    (drafts are saved as they are)."""
    return str(dump_yaml(dict(doc)))


# ----- dry-run -------------------------------------------------------------------------------------
#: the products scene the server writes into its workspace when started with `--product L --right R`
PRODUCTS_SCENE_FILE = "scenes/products.yaml"


def write_products_scene(workspace: Any, left: str | Path, right: str | Path) -> str:
    """Write (atomically) the products scene file of the pair the server was started with into the
    workspace; returns its workspace-relative path. Product paths are relative to the file, as
    `sequencer.product_scene` reads them (the products may live outside the workspace)."""
    path = workspace.resolve(PRODUCTS_SCENE_FILE)
    left_p, right_p = Path(left).resolve(), Path(right).resolve()
    doc = {"format_version": 1, "name": f"products {left_p.name} + {right_p.name}",
           "description": "the world of the stereo products the server was started with (vtt serve --product)",
           "products": {"left": os.path.relpath(left_p, path.parent), "right": os.path.relpath(right_p, path.parent)}}
    workspace.write_text(PRODUCTS_SCENE_FILE, yaml.safe_dump(doc, sort_keys=False))
    return PRODUCTS_SCENE_FILE


def read_scope(workspace: Any, allowed_products: Collection[Path] = ()) -> ReadScope:
    """What the sequencer may read for the browser's drafts: the workspace (a draft's scene is relative
    to its root), and the products the server was started with (the planner named them on the command
    line)."""
    if workspace is None:
        return ReadScope(files=frozenset(Path(a) for a in allowed_products))
    root = Path(workspace.root)
    return ReadScope(roots=(root,), files=frozenset(Path(a) for a in allowed_products), home=root)


def contained_scene(seq: SequenceDoc, workspace: Any, allowed_products: Collection[Path] = ()) -> SequenceDoc:
    """The sequence with its scene checked for the browser by the sequencer's one resolver
    (`sequencer.scene_ref.resolve_scene`, within `read_scope`): a built-in scene name, or a scene file
    inside the workspace (resolved there); anything else on the server's disk is refused. A products
    scene file's products must be inside the workspace too, or be among `allowed_products`."""
    scene = str(seq.scene or "")
    if workspace is None and is_file_reference(scene):
        raise VttError(f"scene {scene!r} is not a built-in scene ({', '.join(list_scenes())})")
    ref = sequence_scene(seq, read_scope(workspace, allowed_products))
    if ref.kind == "products":
        is_products_scene(ref.path, ref.scope)  # its products within the same scope, or SceneError naming the field
    return seq if ref.kind == "built-in" else dataclasses.replace(seq, scene=str(ref.path))


def run_sequence(doc: Mapping[str, Any], *, seed: int = 0, progress: ProgressFn | None = None,
                 workspace: Any = None, allowed_products: Collection[Path] = ()) -> dryrun.DryRunResult:
    """`sequencer.dryrun.run_sequence` on the draft; the scene must be built in or a file inside the
    workspace (see `contained_scene`)."""
    seq, issues = sequence_from_dict(doc)
    if seq is None:
        raise VttError("the draft cannot be parsed: " + "; ".join(str(i) for i in issues))
    return dryrun.run_sequence(contained_scene(seq, workspace, allowed_products), seed=seed, progress=progress,
                               scope=read_scope(workspace, allowed_products))


def run_plan(docs: Sequence[Mapping[str, Any]], *, name: str = "plan", seed: int = 0,
             progress: ProgressFn | None = None, workspace: Any = None,
             allowed_products: Collection[Path] = ()) -> dryrun.PlanResult:
    """`sequencer.dryrun.run_plan` on the plan's drafts, each scene contained as for one sequence."""
    seqs = []
    for k, doc in enumerate(docs):
        seq, issues = sequence_from_dict(doc, source=f"<plan sequence {k + 1}>")
        if seq is None:
            raise VttError(f"plan sequence {k + 1} cannot be parsed: " + "; ".join(str(i) for i in issues))
        seqs.append(contained_scene(seq, workspace, allowed_products))
    return dryrun.run_plan(seqs, name=name, seed=seed, progress=progress,
                           scope=read_scope(workspace, allowed_products))
