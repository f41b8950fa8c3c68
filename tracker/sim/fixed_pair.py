"""A stereo pair fixed to the rover at one pointing (a body-mounted Hazcam pair, or a mast pair at its
packaged model's pointing): the packaged camera files it is read from, the right eye made from the left
one by the published baseline, and the rendering of both eyes through their TRUE models, labelled with
the FLIGHT ones. The MER Hazcams (`tracker.sim.hazcam`), the Perseverance pairs (`tracker.sim.m2020_render`)
and Curiosity's (`tracker.sim.msl_render`) are built on it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from typing import Any

import numpy as np

from tracker.camera import CameraModel
from tracker.errors import SceneError
from tracker.frames import Pose
from tracker.sim.error_sources import ErrorSources, icer_like
from tracker.sim.render import FixedCameraShot, RenderedImage, Renderer
from tracker.support.safe_yaml import load_yaml_text


def packaged_camera_file(file_name: str) -> tuple[Any, str]:
    """(the parsed mapping, its path as text) of a packaged camera file in `tracker/sim/cameras/`."""
    path = resources.files("tracker.sim") / "cameras" / file_name
    if not path.is_file():
        raise SceneError(f"{path}: no such packaged camera file")
    return load_yaml_text(path.read_text(encoding="utf-8"), source=str(path)), str(path)


def moved_along_hx(cam: CameraModel, baseline_m: float) -> CameraModel:
    """`cam` moved by `baseline_m` along its own image x axis (Hx, normalised: a label's 6-digit A leaves
    it about 1e-8 off unit): the other eye of a parallel stereo pair (negative: to the left)."""
    hx = cam.Hx / float(np.linalg.norm(cam.Hx))
    return dataclasses.replace(cam, C=cam.C + float(baseline_m) * hx)


def checked_baseline(d: Any, source: str, allowed: tuple[float, float]) -> float:
    """The file's `stereo_baseline_m`, within `allowed`; `SceneError` naming the file and field."""
    try:
        baseline = float(d["stereo_baseline_m"])
    except (KeyError, TypeError, ValueError) as err:
        raise SceneError(f"{source}: stereo_baseline_m is missing or not a number: {err}") from err
    lo, hi = allowed
    if not lo <= baseline <= hi:
        raise SceneError(f"{source}: stereo_baseline_m {baseline} is not allowed; allowed {lo}..{hi}")
    return baseline


@dataclass(frozen=True)
class PairDraws:
    """Which random draws a pair's renders use, apart from every other camera's: `noise_eyes` the sensor
    noise of the left and right eye (`Renderer._expose`), `error_stream` the calibration errors
    ([seed, 12, error_stream])."""

    noise_eyes: tuple[int, int]
    error_stream: int


@dataclass(frozen=True)
class FixedShot:
    """One pair's exposure: the FLIGHT and TRUE models of both eyes, what the images are labelled with
    (instrument, instrument_host_id), where the mast stands for the body's shadow (az, el, rad)."""

    flight: tuple[CameraModel, CameraModel]
    true: tuple[CameraModel, CameraModel]
    instrument: str
    instrument_host_id: str
    draws: PairDraws
    az_el_rad: tuple[float, float] = (0.0, 0.0)


def true_pair(scene: Any, seed: int, flight: tuple[CameraModel, CameraModel],
              draws: PairDraws) -> tuple[ErrorSources, CameraModel, CameraModel]:
    """The scene's error sources and the TRUE left and right models of a fixed pair of FLIGHT models,
    drawn for rover `seed` from the pair's own stream."""
    errors: ErrorSources = getattr(scene, "errors", None) or ErrorSources.ideal()
    true_l, true_r = errors.true_fixed_pair(flight[0], flight[1],
                                            np.random.default_rng([int(seed), 12, draws.error_stream]))
    return errors, true_l, true_r


def render_fixed_pair(renderer: Renderer, T_site_rover_true: Pose, shot: FixedShot, *, errors: ErrorSources,
                      image_index: int = 0, downlink: bool = False,
                      progress: Callable[[int, int], None] | None = None) -> tuple[RenderedImage, RenderedImage]:
    """Left and right images through the TRUE cameras, labelled with the FLIGHT models; downlink :
    compressed at the error sources' `downlink_bits_per_pixel`; progress(done, total) per chunk."""
    chunks = Renderer.camera_chunks(shot.true[0]) + Renderer.camera_chunks(shot.true[1])
    done = [0]

    def tick() -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], chunks)

    out = []
    az, el = shot.az_el_rad
    for k, eye in enumerate(("LEFT", "RIGHT")):
        true = shot.true[k]
        exposure = FixedCameraShot(camera=true, eye_name=eye, eye=shot.draws.noise_eyes[k], az_rad=az, el_rad=el,
                                   image_index=image_index, ifov_rad=1.0 / float(true.hs))
        img = renderer.render_fixed_camera(T_site_rover_true, exposure, tick=tick)
        pixels = img.image
        if downlink and errors.downlink_bits_per_pixel is not None:
            pixels = icer_like(pixels, errors.downlink_bits_per_pixel)
        out.append(dataclasses.replace(img, image=pixels, camera=shot.flight[k], full_camera=shot.flight[k],
                                       instrument=shot.instrument, instrument_host_id=shot.instrument_host_id))
    return out[0], out[1]


def render_with_progress(render: Callable[[Callable[[int, int], None]], Any]) -> tuple[Any, float]:
    """(what `render(progress)` returns, its wall time in ms), a progress bar on stderr meanwhile (for the
    `vtt render` commands of the fixed pairs)."""
    import sys
    import time

    from tqdm import tqdm

    bar = tqdm(total=0, desc="render", unit="chunk", file=sys.stderr, disable=None, leave=False)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.n = done
        bar.refresh()

    t0 = time.perf_counter()
    try:
        result = render(progress)
    finally:
        bar.close()
    return result, 1e3 * (time.perf_counter() - t0)


@dataclass(frozen=True)
class PairRun:
    """A `vtt render` of a fixed pair: the checked output folder, the scene, the rig, the rover's (start)
    pose, both rendered images and the render's wall time (ms)."""

    out: Any
    scene: Any
    rig: Any
    T_site_rover: Pose
    left: RenderedImage
    right: RenderedImage
    render_ms: float

    def summary(self, rover: str, camera: str, seed: int) -> dict[str, Any]:
        """The keys every fixed pair's `vtt render --json` prints beside its files."""
        scene, left, right = self.scene, self.left, self.right
        return {"scene": scene.name, "rover": rover, "camera": camera, "seed": int(seed),
                "errors": scene.errors.mode if getattr(scene, "errors", None) is not None else "ideal",
                "size_px": [int(left.image.shape[1]), int(left.image.shape[0])],
                "target_xy_px": {"left": left.truth.target_xy_px, "right": right.truth.target_xy_px},
                "render_ms": self.render_ms}


def run_pair(out_dir: Any, scene_ref: Any, build: Callable[[Any], Any], image_index: int) -> PairRun:
    """Check the output folder (before seconds of rendering), load the scene, `build(scene)` its rig and
    render the downlinked pair at the scene's start pose with a progress bar."""
    from tracker.errors import ProductError
    from tracker.sim.scene import load_scene
    from tracker.support.output_paths import check_output_folder

    out = check_output_folder(out_dir, error=ProductError)
    scene = load_scene(scene_ref)
    rig = build(scene)
    T = scene.rover_start
    (left, right), render_ms = render_with_progress(
        lambda progress: rig.render_pair(T, image_index=image_index, progress=progress, downlink=True))
    return PairRun(out=out, scene=scene, rig=rig, T_site_rover=T, left=left, right=right, render_ms=render_ms)
