"""Write a simulated Curiosity (MSL) stereo pair as MSL's PDS archive holds one: per eye a `.IMG` (the ODL3
label, then 16-bit MSB pixels) and its detached PDS3 `.LBL` with `^IMAGE = ("FILE.IMG", n)`, named by
their MSL product ids (NLB_<sclk>EDR_F<site><drive>NCAM<seq>M1, FRA_... FHAZ... for the front Hazcams);
and beside them the left image's true rover-frame XYZ (`<left id>-simulation_truth_xyz.npy`), which a real
archive has no counterpart of. Every file is written atomically.
"""

from __future__ import annotations

import datetime
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tracker.errors import ProductError
from tracker.frames import Pose
from tracker.mars import SOL_S
from tracker.sim.msl_label import ATTACHED, DETACHED, MslEdrSpec, label_body
from tracker.sim.msl_render import MslPair
from tracker.sim.pds3_label import RECORD_KEYWORDS, Text, attached_label, encode_label, label_module
from tracker.sim.render import RenderedImage
from tracker.support.atomic_file import atomic_write_bytes
from tracker.support.output_paths import output_file

#: the real sol-3423 RDR's sclk (SPACECRAFT_CLOCK_START_COUNT of NRB_701384494RAD_...) and a Mars solar day
#: (tracker.mars.SOL_S): a simulated sol's sclk is placed from them (an estimate: the clock's real
#: correlation is not modelled)
REFERENCE_SOL, REFERENCE_SCLK_S = 3423, 701384494.811
#: the sols whose sclk keeps the product id's nine digits (1e8 <= sclk < 1e9)
MAX_SOL = REFERENCE_SOL + int((1e9 - REFERENCE_SCLK_S) // SOL_S) - 1
#: per camera kind: the product id's camera letter and sequence prefix (NCAM00200, FHAZ00323 on real ids)
_ID_PARTS = {"NAV": ("N", "NCAM"), "FHAZ": ("F", "FHAZ")}


@dataclass(frozen=True)
class MslObservation:
    """Where and when the pair was taken: sol, the ten-element motion counter (SITE, DRIVE, ... IC), the
    rover's pose estimate the labels carry and the sequence number."""

    sol: int
    motion_counter: tuple[int, ...]
    T_site_rover_est: Pose
    sequence: int = 1

    def sclk_s(self) -> float:
        return REFERENCE_SCLK_S + (self.sol - REFERENCE_SOL) * SOL_S


def product_id(pair: MslPair, eye: str, obs: MslObservation) -> str:
    """An MSL EDR id: camera, eye, string, _, sclk (9 digits), EDR, _F, site (3 digits), drive (4), the
    sequence (NCAM + 5 digits), M1 (the real NRB id's venue and version)."""
    cam, seq = _ID_PARTS[pair.kind]
    site, drive = obs.motion_counter[0], obs.motion_counter[1]
    return (f"{cam}{eye[0]}{pair.string}_{int(obs.sclk_s()):09d}EDR_F{site % 1000:03d}{drive % 10000:04d}"
            f"{seq}{obs.sequence % 100000:05d}M1")


def edr_spec(rendered: RenderedImage, pair: MslPair, obs: MslObservation, when: datetime.datetime) -> MslEdrSpec:
    return MslEdrSpec(product_id=product_id(pair, rendered.eye, obs),
                      instrument_id=f"{pair.kind}_{rendered.eye}_{pair.string}", kind=pair.kind, string=pair.string,
                      sol=obs.sol, sclk_s=obs.sclk_s(), motion_counter=obs.motion_counter,
                      T_site_rover_est=obs.T_site_rover_est, T_rover_head=pair.T_rover_head, creation_time=when)


def product_files(rendered: RenderedImage, spec: MslEdrSpec) -> tuple[bytes, bytes]:
    """(the .IMG, the .LBL) of one eye: the IMG's ODL3 label in whole records of one image line, then the
    pixels; the detached label saying the same of the IMG's records and pointing into it."""
    img = np.asarray(rendered.image)
    if img.ndim != 2 or img.dtype != np.uint16:
        raise ProductError(f"rendered image must be (lines, samples) uint16, got {img.dtype} {img.shape}")
    record_bytes, lines = 2 * img.shape[1], img.shape[0]
    head = attached_label(label_body(rendered, spec, ATTACHED), record_bytes=record_bytes, data_records=lines,
                          version=("ODL_VERSION_ID", "ODL3"))
    label_records = len(head) // record_bytes
    detached = label_module([
        (RECORD_KEYWORDS[0], "PDS3"), (RECORD_KEYWORDS[1], "FIXED_LENGTH"), (RECORD_KEYWORDS[2], record_bytes),
        (RECORD_KEYWORDS[3], label_records + lines), (RECORD_KEYWORDS[4], label_records),
        ("^IMAGE", [Text(f"{spec.product_id}.IMG"), label_records + 1]),
        *label_body(rendered, spec, DETACHED).items()])
    return head + np.ascontiguousarray(img.astype(">i2")).tobytes(), encode_label(detached).encode("ascii")


def write_pair(out: Path, left: RenderedImage, right: RenderedImage, pair: MslPair,
               obs: MslObservation) -> dict[str, str]:
    """Write both eyes (.IMG + .LBL) and the left image's true XYZ into `out`; the paths by role (the
    .LBL files as left and right: they are what a reader opens)."""
    from tracker.sim.xyz_writer import true_xyz_m

    when = datetime.datetime.now(datetime.UTC)
    paths: dict[str, str] = {}
    try:
        for img, role in ((left, "left"), (right, "right")):
            spec = edr_spec(img, pair, obs, when)
            data, label = product_files(img, spec)
            atomic_write_bytes(output_file(out, f"{spec.product_id}.IMG", error=ProductError), data)
            lbl = output_file(out, f"{spec.product_id}.LBL", error=ProductError)
            atomic_write_bytes(lbl, label)
            paths[role] = str(lbl)
        xyz = io.BytesIO()
        np.save(xyz, true_xyz_m(left, frame="ROVER_FRAME"))
        xyz_path = output_file(out, f"{Path(paths['left']).stem}-simulation_truth_xyz.npy", error=ProductError)
        atomic_write_bytes(xyz_path, xyz.getvalue())
    except OSError as err:
        raise ProductError(f"{out}: cannot write the MSL pair: {err}") from err
    paths["xyz_truth"] = str(xyz_path)
    return paths
