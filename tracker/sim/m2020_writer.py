"""Write a simulated Perseverance Navcam or front Hazcam pair as the raw-image site publishes one: per eye
an 8-bit RGB PNG and its `<stem>-metadata.json` with the keys `ground.m2020_products` reads, named in the
site's pattern (NLF_/NRF_<sol>_<sclk>_<ms>ECM_N<site><drive>NCAM<seq>_01_095J01, FLF_/FRF_... FHAZ<seq>
for the front Hazcams); and, beside them, the
simulator's truth in a file of its own (`<left stem>-simulation_truth.json` and the left image's true
rover-frame XYZ, `<left stem>-simulation_truth_xyz.npy`), which a real release has no counterpart of.

The record carries what a real one does, no more: the camera model (rover frame), the mast pointing, the
rover's site-frame position `xyz` with `site` and `drive`, `sclk`, `sol`; no rover attitude.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tracker.camera import CameraModel
from tracker.errors import ProductError
from tracker.frames import Pose
from tracker.mars import SOL_S
from tracker.sim.m2020_render import M2020Pair
from tracker.sim.render import RenderedImage
from tracker.support.atomic_file import atomic_write_bytes, atomic_write_text
from tracker.support.output_paths import output_file

DETECTOR_WIDTH_PX, DETECTOR_HEIGHT_PX = 5120, 3840  # Maki et al. 2020, Space Sci. Rev. 216:137
#: the real sol-670 record's sclk (NLF_0670_0726421423_362ECM_...) and a Mars solar day (tracker.mars.SOL_S):
#: a simulated sol's sclk is placed from them (an estimate: the clock's real correlation is not modelled)
REFERENCE_SOL, REFERENCE_SCLK_S = 670, 726421425.133
#: 12-bit DN to the site's 8-bit PNGs: a linear scale, an estimate (the rover's own companding table is
#: not at hand; the real records say decompand false, that is 8-bit values as downlinked)
DN12_MAX, DN8_MAX = 4095, 255
_EYE_LETTER = {"LEFT": "L", "RIGHT": "R"}
#: per instrument: the file name's camera letter and sequence prefix, and the record's `instrument` of an
#: eye (the real records' NAVCAM_LEFT; the front Hazcams' FRONT_HAZCAM_LEFT_A, string A as the reader
#: `ground.m2020_products` takes it)
_NAMES = {"NAVCAM": ("N", "NCAM", "NAVCAM_{eye}"), "FRONT_HAZCAM": ("F", "FHAZ", "FRONT_HAZCAM_{eye}_A")}


@dataclass(frozen=True)
class M2020Observation:
    """Where and when the pair was taken, as the record names it: sol, site and drive (the rover motion
    counter's two parts the record carries), the rover's position in the site frame (metres) and the image
    sequence number."""

    sol: int
    site: int
    drive: int
    rover_xyz_site_m: tuple[float, float, float]
    sequence: int = 1

    def sclk_s(self) -> float:
        return REFERENCE_SCLK_S + (self.sol - REFERENCE_SOL) * SOL_S


def product_stem(eye: str, obs: M2020Observation, instrument: str = "NAVCAM") -> str:
    """The raw-image site's file stem: N (F for a front Hazcam), the eye, F, sol, sclk seconds and
    milliseconds, ECM, N + site (3 digits) + drive (4 digits), NCAM (FHAZ) + sequence (5 digits), then the
    real record's `_01_095J01` tail."""
    sclk = obs.sclk_s()
    sec, ms = int(sclk), int(round(1e3 * (sclk - int(sclk)))) % 1000
    cam, seq, _ = _NAMES[instrument]
    return (f"{cam}{_EYE_LETTER[eye]}F_{obs.sol:04d}_{sec:010d}_{ms:03d}ECM_N{obs.site:03d}{obs.drive:04d}"
            f"{seq}{obs.sequence:05d}_01_095J01")


def model_component_list(cam: CameraModel) -> str:
    """C;A;H;V;O;R;E;MTYPE;MPARM as the record writes it, each number in full (repr) so it reads back equal."""
    def vec(v: np.ndarray) -> str:
        return "(" + ",".join(repr(float(x)) for x in v) + ")"

    assert cam.O is not None and cam.R is not None and cam.E is not None and cam.mtype is not None
    return ";".join([vec(cam.C), vec(cam.A), vec(cam.H), vec(cam.V), vec(cam.O), vec(cam.R), vec(cam.E),
                     str(int(cam.mtype)), repr(float(cam.mparm))])


def metadata_record(img: RenderedImage, pair: M2020Pair, obs: M2020Observation, stem: str) -> dict[str, Any]:
    """The `-metadata.json` record of one eye: the keys of a real record that the reader reads."""
    h, w = img.image.shape
    s = pair.scale_factor
    cam = img.camera
    return {
        "credit": "simulated (vtt render --rover m2020)", "sol": obs.sol, "imageid": stem[:-2],
        "subframe_rect": [1.0, 1.0, float(w * s), float(h * s)], "scale_factor": s,
        "instrument": _NAMES[pair.instrument][2].format(eye=img.eye), "mast_az": pair.mast_az_deg, "mast_el": pair.mast_el_deg,
        "sclk": obs.sclk_s(), "sample_type": "Full", "dimension": f"({w},{h})",
        "camera_position": "(" + ",".join(repr(float(x)) for x in cam.C) + ")",
        "xyz": "(" + ",".join(repr(float(x)) for x in obs.rover_xyz_site_m) + ")",
        "camera_model_type": "CAHVORE", "site": obs.site, "drive": obs.drive,
        "camera_model_component_list": model_component_list(cam),
        "decompand": False, "debayer": False, "flatfield": False, "radiometric": False, "inpaint": False,
        "cropped": False,
    }


def png_bytes(image_dn12: np.ndarray) -> bytes:
    """The 12-bit image as the site's 8-bit RGB PNG, the grey value in all three bands (one band rendered)."""
    from PIL import Image

    u8 = np.clip(np.rint(image_dn12.astype(np.float64) * (DN8_MAX / DN12_MAX)), 0, DN8_MAX).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(np.dstack([u8, u8, u8]), mode="RGB").save(buf, format="PNG")
    return buf.getvalue()


def truth_record(left: RenderedImage, right: RenderedImage, pair: M2020Pair, scene_name: str,
                 seed: int, stems: tuple[str, str]) -> dict[str, Any]:
    """What the simulator knows and the record does not: the true pose, the true and flight models."""
    def model(c: CameraModel | None) -> dict[str, Any] | None:
        return None if c is None else c.to_dict()

    T: Pose = left.T_site_rover_true
    return {
        "scene": scene_name, "seed": int(seed), "left": stems[0], "right": stems[1],
        "T_site_rover_true": T.to_dict(), "flight_source": pair.source, "baseline_m": pair.baseline_m,
        "true_camera": {"left": model(left.truth.camera), "right": model(right.truth.camera)},
        "flight_camera": {"left": model(left.camera), "right": model(right.camera)},
        "xyz_rover_m": f"{stems[0]}-simulation_truth_xyz.npy",
        "xyz_note": "true surface point of each left pixel, ROVER frame, metres, (0, 0, 0) for sky",
    }


def write_pair(out: Path, left: RenderedImage, right: RenderedImage, pair: M2020Pair,
               obs: M2020Observation, *, scene_name: str, seed: int) -> dict[str, str]:
    """Write both eyes (PNG + record) and the truth files into `out`; their paths by role."""
    from tracker.sim.xyz_writer import true_xyz_m

    stems = (product_stem("LEFT", obs, pair.instrument), product_stem("RIGHT", obs, pair.instrument))
    paths: dict[str, str] = {}
    try:
        for img, stem, role in ((left, stems[0], "left"), (right, stems[1], "right")):
            png = output_file(out, f"{stem}.png", error=ProductError)
            rec = output_file(out, f"{stem}-metadata.json", error=ProductError)
            atomic_write_text(rec, json.dumps(metadata_record(img, pair, obs, stem), indent=2) + "\n")
            atomic_write_bytes(png, png_bytes(img.image))
            paths[role] = str(png)
        xyz = io.BytesIO()
        np.save(xyz, true_xyz_m(left, frame="ROVER_FRAME"))
        xyz_path = output_file(out, f"{stems[0]}-simulation_truth_xyz.npy", error=ProductError)
        atomic_write_bytes(xyz_path, xyz.getvalue())
        truth = output_file(out, f"{stems[0]}-simulation_truth.json", error=ProductError)
        atomic_write_text(truth, json.dumps(truth_record(left, right, pair, scene_name, seed, stems), indent=2) + "\n")
    except OSError as err:
        raise ProductError(f"{out}: cannot write the M2020 pair: {err}") from err
    paths.update(truth=str(truth), xyz_truth=str(xyz_path))
    return paths
