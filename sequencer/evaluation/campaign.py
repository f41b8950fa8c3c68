"""Monte Carlo campaigns of dry-runs: one sequence, N runs with slip, pose-estimator error, lighting,
scene seed and designation error drawn per run, on a local process pool or a Dask cluster.

Every run is the pure function `run_one(spec_dict, run_index) -> dict` of plain data: its parameters come
from `numpy.random.default_rng([campaign seed, run index])` alone, so a run gives the same row serially,
in a process pool or on a Dask worker. With `compare_without_vtt` each run is flown twice on the same
world: VTT guiding the drive, and blind (VTT only watching, the drive going to the designated goal on
the pose estimate), which is the paper's "without VTT" case.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sequencer.validate import load_valid
from tracker.errors import SequenceError
from tracker.sim.scene import SLIP_RANGES, SceneSpec
from tracker.stereo import DISPARITY_SIGMA3_PX
from tracker.support import task_runs as runs_mod
from tracker.support.safe_yaml import YamlRefusedError, load_yaml_file

#: the slip fractions a campaign's slip_scale multiplies (the heading drift is left as the scene has it)
_SCALED_SLIP_KEYS = ("along", "across", "slope_growth_per_deg", "noise")
_MAX_ALONG_SLIP = 0.9

ProgressFn = Callable[[int, int], None]

_SPEC_KEYS = ("name", "description", "sequence", "seed", "runs", "compare_without_vtt", "success", "variations")
_SUCCESS_KEYS = ("max_final_error_m",)
_VARIATION_KEYS = ("slip_scale", "vo_error_fraction", "gyro_bias_rad_per_m", "local_solar_time_h", "scene_seed",
                   "designation_disparity_sigma_px")
_RANGES: dict[str, tuple[float, float]] = {
    "slip_scale": (0.0, 10.0),
    "vo_error_fraction": (0.0, 0.2),
    "gyro_bias_rad_per_m": (-0.01, 0.01),
    "local_solar_time_h": (6.0, 18.0),
}
_DESIGNATION_FOLLOW_M = 0.5
_DESIGNATE = ("VTT_DESIGNATE_SITE", "VTT_DESIGNATE_ROVER", "VTT_DESIGNATE_IMAGE")


# ----- the campaign file ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Variations:
    """What changes from run to run; each range is [low, high], drawn uniformly (None: not varied).

    slip_scale : multiplies the scene's slip fractions (along, across, growth with slope, noise)
    vo_error_fraction : visual odometry error, fraction of the distance (the paper: 1-2 %)
    gyro_bias_rad_per_m : the wheel-odometry/IMU estimator's heading drift per metre
    local_solar_time_h : the sun, hours of local true solar time
    scene_seed : a new terrain and rock field (the scene file's seed) per run; the designation follows
        the target rock into the new world
    designation_disparity_sigma_px : 1-sigma stereo disparity error of the ground designation; moves the
        designated point along the line of sight by R^2 / (f B) * sigma. In a spec file, `ground` is
        the ground tool's own stated error (`tracker.stereo.DISPARITY_SIGMA3_PX` / 3: 0.47 px)
    """

    slip_scale: tuple[float, float] | None = None
    vo_error_fraction: tuple[float, float] | None = None
    gyro_bias_rad_per_m: tuple[float, float] | None = None
    local_solar_time_h: tuple[float, float] | None = None
    scene_seed: bool = False
    designation_disparity_sigma_px: float = 0.0


@dataclass(frozen=True)
class CampaignSpec:
    """A campaign: the sequence (absolute path), the campaign seed, the default run count, variations."""

    name: str
    sequence: str
    seed: int = 0
    runs: int = 10
    compare_without_vtt: bool = True
    max_final_error_m: float = 0.10
    variations: Variations = field(default_factory=Variations)
    description: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Plain data (what `run_one` takes); `from_dict` reads it back."""
        v = asdict(self.variations)
        return {"name": self.name, "description": self.description, "sequence": self.sequence, "seed": self.seed,
                "runs": self.runs, "compare_without_vtt": self.compare_without_vtt,
                "success": {"max_final_error_m": self.max_final_error_m},
                "variations": {k: (list(x) if isinstance(x, tuple) else x) for k, x in v.items() if x is not None}}

    @staticmethod
    def from_dict(data: Any, *, source: str = "<campaign>", base_dir: Path | None = None) -> CampaignSpec:
        return parse_spec(data, source=source, base_dir=base_dir)


def _fail(source: str, field_name: str, message: str) -> SequenceError:
    return SequenceError(f"{source}: field {field_name}: {message}")


def _number(source: str, name: str, v: Any, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
        raise _fail(source, name, f"must be a number in [{lo}, {hi}], got {v!r}")
    if not lo <= float(v) <= hi:
        raise _fail(source, name, f"{v} is out of range; allowed [{lo}, {hi}]")
    return float(v)


def _range(source: str, name: str, v: Any) -> tuple[float, float] | None:
    if v is None:
        return None
    lo, hi = _RANGES[name]
    if isinstance(v, int | float) and not isinstance(v, bool):
        x = _number(source, f"variations.{name}", v, lo, hi)
        return (x, x)
    if not isinstance(v, list | tuple) or len(v) != 2:
        raise _fail(source, f"variations.{name}", f"must be [low, high] within [{lo}, {hi}] (or one number), got {v!r}")
    a = _number(source, f"variations.{name}[0]", v[0], lo, hi)
    b = _number(source, f"variations.{name}[1]", v[1], lo, hi)
    if b < a:
        raise _fail(source, f"variations.{name}", f"low must not exceed high, got {list(v)}")
    return (a, b)


def _check_keys(source: str, prefix: str, data: Any, allowed: tuple[str, ...]) -> dict[str, Any]:
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise _fail(source, prefix or "(top level)", f"must be a mapping, got a {type(data).__name__}")
    unknown = sorted(str(k) for k in data if k not in allowed)
    if unknown:
        where = f"{prefix}.{unknown[0]}" if prefix else unknown[0]
        raise _fail(source, where, f"unknown field; allowed in {prefix or 'the top level'}: {', '.join(allowed)}")
    return data


def parse_spec(data: Any, *, source: str = "<campaign>", base_dir: Path | None = None) -> CampaignSpec:
    """A `CampaignSpec` from a parsed campaign YAML; the sequence path is resolved against `base_dir`
    (the campaign file's folder) and must exist. Errors name the file, the field and what is allowed."""
    top = _check_keys(source, "", data, _SPEC_KEYS)
    seq = top.get("sequence")
    if not isinstance(seq, str) or not seq:
        raise _fail(source, "sequence", f"must be the path of a sequence file, got {seq!r}")
    p = Path(seq)
    if not p.is_absolute() and base_dir is not None:
        p = base_dir / p
    if not p.is_file():
        raise _fail(source, "sequence", f"no such sequence file {seq!r} (looked at {p})")
    seed = top.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise _fail(source, "seed", f"must be an integer in [0, 2^32), got {seed!r}")
    runs = top.get("runs", 10)
    if isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= 100_000:
        raise _fail(source, "runs", f"must be an integer in [1, 100000], got {runs!r}")
    compare = top.get("compare_without_vtt", True)
    if not isinstance(compare, bool):
        raise _fail(source, "compare_without_vtt", f"must be true or false, got {compare!r}")
    success = _check_keys(source, "success", top.get("success"), _SUCCESS_KEYS)
    max_err = _number(source, "success.max_final_error_m", success.get("max_final_error_m", 0.10), 0.001, 10.0)
    var = _check_keys(source, "variations", top.get("variations"), _VARIATION_KEYS)
    scene_seed = var.get("scene_seed", False)
    if not isinstance(scene_seed, bool):
        raise _fail(source, "variations.scene_seed", f"must be true or false, got {scene_seed!r}")
    sigma_in = var.get("designation_disparity_sigma_px", 0.0)
    # `ground`: the designation error the ground tool itself states for its picks (one source of truth)
    if isinstance(sigma_in, str) and sigma_in != "ground":
        raise _fail(source, "variations.designation_disparity_sigma_px",
                    f"must be a number in [0.0, 5.0] or 'ground', got {sigma_in!r}")
    sigma = (DISPARITY_SIGMA3_PX / 3.0 if sigma_in == "ground" else
             _number(source, "variations.designation_disparity_sigma_px", sigma_in, 0.0, 5.0))
    variations = Variations(
        slip_scale=_range(source, "slip_scale", var.get("slip_scale")),
        vo_error_fraction=_range(source, "vo_error_fraction", var.get("vo_error_fraction")),
        gyro_bias_rad_per_m=_range(source, "gyro_bias_rad_per_m", var.get("gyro_bias_rad_per_m")),
        local_solar_time_h=_range(source, "local_solar_time_h", var.get("local_solar_time_h")),
        scene_seed=scene_seed, designation_disparity_sigma_px=sigma)
    name = top.get("name", Path(source).stem if source != "<campaign>" else "campaign")
    return CampaignSpec(name=str(name), sequence=str(p.resolve()), seed=int(seed), runs=int(runs),
                        compare_without_vtt=compare, max_final_error_m=max_err, variations=variations,
                        description=str(top.get("description", "") or ""))


def load_spec(path: str | Path) -> CampaignSpec:
    """Read a campaign YAML file (see `sequences/campaigns/`)."""
    p = Path(path)
    if not p.is_file():
        raise SequenceError(f"{p}: no such campaign file")
    try:
        data = load_yaml_file(p, what="campaign file")
    except YamlRefusedError as err:
        raise SequenceError(f"campaign file: {err}") from err
    return parse_spec(data, source=str(p), base_dir=p.parent)


# ----- one run -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunParameters:
    """What one run drew (plain numbers; None where the campaign does not vary it)."""

    run_index: int
    sim_seed: int
    slip_scale: float | None
    vo_error_fraction: float | None
    gyro_bias_rad_per_m: float | None
    local_solar_time_h: float | None
    scene_seed: int | None
    designation_range_z: float


def draw_parameters(spec: CampaignSpec, run_index: int) -> RunParameters:
    """The run's parameters, from (campaign seed, run index) only."""
    rng = np.random.default_rng([int(spec.seed), int(run_index)])
    v = spec.variations

    def uniform(r: tuple[float, float] | None) -> float | None:
        u = float(rng.uniform())  # always drawn, so each variation keeps its stream position
        return None if r is None else float(r[0] + (r[1] - r[0]) * u)

    sim_seed = int(rng.integers(0, 2**31 - 1))
    slip = uniform(v.slip_scale)
    vo = uniform(v.vo_error_fraction)
    gyro = uniform(v.gyro_bias_rad_per_m)
    lst = uniform(v.local_solar_time_h)
    scene_seed = int(rng.integers(0, 2**31 - 1))
    z = float(rng.standard_normal())
    return RunParameters(run_index=int(run_index), sim_seed=sim_seed, slip_scale=slip, vo_error_fraction=vo,
                         gyro_bias_rad_per_m=gyro, local_solar_time_h=lst,
                         scene_seed=scene_seed if v.scene_seed else None, designation_range_z=z)


def varied_scene_spec(base: SceneSpec, p: RunParameters) -> SceneSpec:
    """The scene spec of one run: slip scaled, the sun moved, a new seed (the base spec is frozen and
    stays as it is)."""
    spec = base
    if p.slip_scale is not None:
        # scaled within the range a scene file allows; along-track slip stops short of 100 % (no motion)
        scaled = {key: float(min(_MAX_ALONG_SLIP if key == "along" else SLIP_RANGES[key][1],
                                 float(getattr(base.slip, key)) * p.slip_scale)) for key in _SCALED_SLIP_KEYS}
        spec = dataclasses.replace(spec, slip=dataclasses.replace(base.slip, **scaled))
    if p.local_solar_time_h is not None:
        spec = dataclasses.replace(spec, sun=base.sun.at_local_solar_time(float(p.local_solar_time_h)))
    if p.scene_seed is not None:
        spec = dataclasses.replace(spec, seed=int(p.scene_seed))
    return spec


def _simulator_spec(sequence_path: str, spec: Any) -> SceneSpec:
    """The simulator scene spec a campaign varies (a products scene has no slip, sun or seed to draw)."""
    if not isinstance(spec, SceneSpec):
        raise SequenceError(f"{sequence_path}: field scene: {spec.name!r} is a products scene; allowed for a "
                            "campaign: a simulator scene (its slip, sun and seed are what a campaign varies)")
    return spec


def _format_lst(hours: float) -> str:
    total = int(round(hours * 3600.0))
    return f"{total // 3600:02d}:{(total // 60) % 60:02d}:{total % 60:02d}"


def _designation_shift(sequence: Any, state: Any, base_target_site_m: np.ndarray | None, scene: Any,
                       sigma_px: float, z: float) -> dict[str, float]:
    """Move the first designation: into the new world (with the target rock) and along the line of sight
    by the drawn ranging error. Returns what was done (for the run's row)."""
    cmd = next((c for c in sequence.commands if c.mnemonic in _DESIGNATE), None)
    info = {"designation_range_error_m": 0.0, "designation_range_m": float("nan")}
    if cmd is None:
        return info
    mast = state.mast
    T = state.rover.T_site_rover_est
    a = dict(cmd.args)
    if cmd.mnemonic == "VTT_DESIGNATE_IMAGE":
        r = float(a["range_m"])
        dr = r * r / (mast.focal_px * mast.baseline_m) * sigma_px * z
        a["range_m"] = max(0.5, r + dr)
        info.update(designation_range_error_m=float(a["range_m"] - r), designation_range_m=r)
        cmd.args = a
        return info
    p = np.array([float(a["x_m"]), float(a["y_m"]), float(a["z_m"])])
    p_site = T.apply(p) if cmd.mnemonic == "VTT_DESIGNATE_ROVER" else p
    new_target = np.asarray(scene.target.p_site_m, dtype=float)
    base = new_target if base_target_site_m is None else base_target_site_m
    if float(np.linalg.norm(p_site[:2] - base[:2])) <= _DESIGNATION_FOLLOW_M:
        # the shipped pick carries the ground tool's error measured on ONE rendered pair; a run draws its
        # own from the ground tool's range covariance below, so it starts from this world's true rock
        # (shifting the shipped pick would count the designation error twice)
        p_site = new_target.copy()
    p_rover = T.inverse().apply(p_site)
    az, el = mast.pointing_for(p_rover)
    c = mast.cameras(az, el)[0].C
    ray = p_rover - c
    r = float(np.linalg.norm(ray))
    dr = r * r / (mast.focal_px * mast.baseline_m) * sigma_px * z
    p_rover = c + (r + dr) * ray / r
    out = T.apply(p_rover) if cmd.mnemonic == "VTT_DESIGNATE_SITE" else p_rover
    a.update(x_m=float(out[0]), y_m=float(out[1]), z_m=float(out[2]))
    cmd.args = a
    info.update(designation_range_error_m=float(dr), designation_range_m=r)
    return info


def blind_variant(sequence: Any) -> Any:
    """The same sequence with VTT watching only: every MOB_GOTO_VTT drives to its goal as designated,
    on the pose estimate alone (vtt_role TRACK_ONLY), and goes on to that goal, with the same tolerance,
    whatever the tracker declares."""
    from sequencer.dictionary import load_dictionary

    goto = load_dictionary().command("MOB_GOTO_VTT")
    default_tol = next((a.default for a in goto.args if a.name == "goal_tolerance_m"), None)
    seq = copy.deepcopy(sequence)
    for c in seq.commands:
        if c.mnemonic == "MOB_GOTO_VTT":
            tol = c.args.get("goal_tolerance_m", default_tol)
            extra: dict[str, Any] = {"vtt_role": "TRACK_ONLY", "continue_on_failure": True}
            if tol is not None:
                extra["failure_goal_tolerance_m"] = max(0.1, float(tol))
            c.args = {**c.args, **extra}
    return seq


def _make_state(scene: Any, renderer: Any, p: RunParameters) -> Any:
    """The run's start: the one world builder (`sequencer.world.build_world`) as `vtt dry-run` uses
    it (true cameras and head angles render; the tracker gets the flight models), with this run's
    calibration draw (its seed), the shared renderer and the drawn estimator errors."""
    from sequencer.dryrun import DryRunState
    from sequencer.world import WorldOverrides
    from tracker.sim.estimators import VisualOdometry

    vo = None if p.vo_error_fraction is None else VisualOdometry(error_fraction=p.vo_error_fraction)
    return DryRunState.start(scene, p.sim_seed, WorldOverrides(renderer=renderer, visual_odometry=vo,
                                                               gyro_bias_rad_per_m=p.gyro_bias_rad_per_m))


@dataclass(frozen=True)
class FinalErrors:
    """Target errors at the end of a dry-run (metres).

    rover_frame_m : |where the rover believes the target is, relative to itself - where it truly is|
    site_m : the site-frame distance between the tracker's estimate and the true point
    designated_rover_frame_m : the same as rover_frame_m for the designated point (what a rover without
        VTT would act on): designation error plus the pose estimator's drift
    """

    rover_frame_m: float
    site_m: float
    designated_rover_frame_m: float


def final_errors(result: Any) -> FinalErrors:
    """The errors at the last record of a `DryRunResult` that has a target and its truth."""
    recs = [r for r in result.records if r.target_est_site_m is not None and r.target_true_site_m is not None]
    nan = float("nan")
    if not recs:
        return FinalErrors(nan, nan, nan)
    last = recs[-1]
    est_r = last.T_site_rover_est.inverse().apply(last.target_est_site_m)
    true_r = last.T_site_rover_true.inverse().apply(last.target_true_site_m)
    designated = next((r.target_est_site_m for r in result.records if r.kind == "designate"
                       and r.target_est_site_m is not None), recs[0].target_est_site_m)
    des_r = last.T_site_rover_est.inverse().apply(designated)
    return FinalErrors(rover_frame_m=float(np.linalg.norm(est_r - true_r)),
                       site_m=float(np.linalg.norm(last.target_est_site_m - last.target_true_site_m)),
                       designated_rover_frame_m=float(np.linalg.norm(des_r - true_r)))


def summarize_dry_run(result: Any) -> dict[str, Any]:
    """Plain numbers of a dry-run for the campaign rows and the claims."""
    ups = result.updates
    tracked = [u for u in ups if not u.lost]
    ncc = [u.ncc_score for u in ups if u.ncc is not None and math.isfinite(u.ncc_score)]
    mags = [u.magnification for u in tracked if not u.acquisition]
    rolls = [u.roll_rad for u in tracked if not u.acquisition]
    fe = final_errors(result)
    path = result.true_path_site_m
    traverse = float(np.sum(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1))) if len(path) > 1 else 0.0
    return {
        "status": result.status, "vtt_updates": len(ups), "tracked": len(tracked),
        "lost": sum(1 for u in ups if u.lost),
        "failures": sum(1 for u in ups if u.status.value == "FAILURE"),
        "ncc_min": min(ncc) if ncc else float("nan"), "ncc_max": max(ncc) if ncc else float("nan"),
        "ncc_median": float(np.median(ncc)) if ncc else float("nan"),
        "ncc_scores": [float(v) for v in ncc],
        "magnification_total": float(np.prod(mags)) if mags else 1.0,
        "roll_change_deg": float(np.degrees(np.sum(rolls))) if rolls else 0.0,
        "final_error_m": fe.rover_frame_m, "final_site_error_m": fe.site_m,
        "final_designated_error_m": fe.designated_rover_frame_m,
        "final_distance_to_target_m": float(result.final_distance_to_target_m),
        "traverse_m": traverse,
        "loss_reasons": sorted({r.value for u in ups for r in u.loss_reasons}),
    }


def run_one(spec_dict: dict[str, Any], run_index: int) -> dict[str, Any]:
    """One campaign run as plain data: the drawn parameters, the VTT run's figures and (with
    `compare_without_vtt`) the blind run's final error. Pure: depends on its arguments only."""
    from sequencer.dryrun import DryRun
    from sequencer.scene_ref import sequence_scene
    from sequencer.world import scene_spec, scene_world
    from tracker.sim.render import Renderer
    from tracker.sim.scene import build_world

    t0 = time.perf_counter()
    spec = parse_spec(spec_dict, source=f"campaign {spec_dict.get('name', '')}")
    p = draw_parameters(spec, run_index)
    sequence = load_valid(spec.sequence)
    ref = sequence_scene(sequence)  # the scene the sequence's dry-run flies
    scene = build_world(varied_scene_spec(_simulator_spec(spec.sequence, scene_spec(ref)), p))
    base_target = None
    if p.scene_seed is not None:  # the designated rock of the scene as the sequence names it (built once)
        base_target = np.asarray(scene_world(ref).target.p_site_m, dtype=float)
    renderer = Renderer(scene)
    if p.local_solar_time_h is not None:
        sequence.local_solar_time = _format_lst(p.local_solar_time_h)
    row: dict[str, Any] = {"run": int(run_index), "parameters": asdict(p)}
    sigma = spec.variations.designation_disparity_sigma_px
    state = _make_state(scene, renderer, p)
    seq_vtt = copy.deepcopy(sequence)
    row.update(_designation_shift(seq_vtt, state, base_target, scene, sigma, p.designation_range_z))
    result = DryRun(seq_vtt, seed=p.sim_seed, state=state, keep_images=False).run()
    row.update(summarize_dry_run(result))
    if spec.compare_without_vtt:
        state_b = _make_state(scene, renderer, p)
        seq_b = blind_variant(sequence)
        _designation_shift(seq_b, state_b, base_target, scene, sigma, p.designation_range_z)
        blind = DryRun(seq_b, seed=p.sim_seed, state=state_b, keep_images=False).run()
        b = summarize_dry_run(blind)
        row["without_vtt"] = {"status": b["status"], "final_error_m": b["final_designated_error_m"],
                              "final_distance_to_target_m": b["final_distance_to_target_m"],
                              "traverse_m": b["traverse_m"], "tracked_error_m": b["final_error_m"]}
    row["success"] = bool(row["status"] == "SUCCESS" and math.isfinite(row["final_error_m"])
                          and row["final_error_m"] <= spec.max_final_error_m)
    row["wall_s"] = time.perf_counter() - t0
    return _plain(row)


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


# ----- running many --------------------------------------------------------------------------------------
def run_serial(spec: CampaignSpec, runs: int, *, progress: ProgressFn | None = None) -> list[dict[str, Any]]:
    return _rows(runs_mod.run_all(run_one, spec.to_dict(), runs, mode="serial", progress=progress), runs)


def run_pool(spec: CampaignSpec, runs: int, *, workers: int = 2, progress: ProgressFn | None = None
             ) -> list[dict[str, Any]]:
    """Runs on a local process pool (spawned workers: no state inherited from this process)."""
    return _rows(runs_mod.run_all(run_one, spec.to_dict(), runs, mode="pool", workers=workers,
                                  progress=progress), runs)


def run_dask(spec: CampaignSpec, runs: int, *, scheduler: str, progress: ProgressFn | None = None,
             timeout_s: float = 30.0) -> list[dict[str, Any]]:
    """Runs on a Dask distributed cluster (`tcp://host:port` or a scheduler file path)."""
    client = runs_mod.connect_dask(scheduler, timeout_s=timeout_s, error=SequenceError)
    try:
        return _rows(runs_mod.run_all(run_one, spec.to_dict(), runs, mode="dask", client=client,
                                      progress=progress), runs)
    finally:
        client.close()


def _rows(outcome: runs_mod.Outcome, runs: int) -> list[dict[str, Any]]:
    return [outcome.rows[i] for i in range(runs) if i in outcome.rows]


def journal_for(spec: CampaignSpec, path: Path) -> runs_mod.Journal:
    """The JSON-lines journal of this campaign (its spec, seed and sequence name it) at `path`."""
    return runs_mod.Journal(path, {"campaign": spec.name, "spec": _plain(spec.to_dict())}, owner="campaign",
                            error=SequenceError)


def percentiles(values: Iterable[float]) -> dict[str, float]:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"p50": float("nan"), "p95": float("nan"), "max": float("nan"), "n": 0}
    return {"p50": float(np.percentile(v, 50)), "p95": float(np.percentile(v, 95)), "max": float(v.max()),
            "n": int(v.size)}


def summarize(spec: CampaignSpec, rows: Sequence[dict[str, Any]], *, mode: str, wall_s: float) -> dict[str, Any]:
    """The campaign's JSON document: rates, error percentiles, loss counts and the per-run rows."""
    failed = [r for r in rows if runs_mod.is_failed(r)]
    rows = [r for r in rows if not runs_mod.is_failed(r)]
    n = len(rows)
    out: dict[str, Any] = {
        "campaign": spec.name, "sequence": spec.sequence, "seed": spec.seed, "runs": n, "mode": mode,
        "failed_runs": [{"run": r["run"], "reason": r["reason"]} for r in failed],
        "success_rate": float(sum(1 for r in rows if r["success"]) / n) if n else float("nan"),
        "status_counts": {s: sum(1 for r in rows if r["status"] == s) for s in sorted({r["status"] for r in rows})},
        "final_error_m": percentiles(r["final_error_m"] for r in rows),
        "final_site_error_m": percentiles(r["final_site_error_m"] for r in rows),
        "losses": {"lost_updates": int(sum(r["lost"] for r in rows)),
                   "runs_with_loss": int(sum(1 for r in rows if r["lost"] > 0)),
                   "failures": int(sum(1 for r in rows if r["failures"] > 0))},
        "max_final_error_m": spec.max_final_error_m,
        "variations": spec.to_dict()["variations"],
        "wall_s": wall_s,
    }
    if rows and "without_vtt" in rows[0]:
        out["final_error_without_vtt_m"] = percentiles(r["without_vtt"]["final_error_m"] for r in rows)
    out["rows"] = list(rows)
    return out


@dataclass(frozen=True)
class CampaignExecution:
    """Where and how a campaign's runs execute: a Dask `scheduler` address (else a process pool of
    `workers`; 1 worker runs serially in this process), the JSON-lines `journal` each finished run goes to
    at once, `resume` to skip the runs already there, and how long a Dask cluster may have no worker."""

    workers: int = 2
    scheduler: str | None = None
    journal: Path | None = None
    resume: bool = False
    no_worker_timeout_s: float = runs_mod.NO_WORKER_TIMEOUT_S


def run_campaign(spec: CampaignSpec, runs: int | None = None, *, execution: CampaignExecution | None = None,
                 progress: ProgressFn | None = None, task: runs_mod.Task | None = None) -> dict[str, Any]:
    """Run a campaign as `execution` says (default: a pool of 2 workers, no journal) and summarize it.
    A run that fails is a failed row, not the end of the campaign; a lost cluster ends it early with
    `stopped` set and the rows finished so far. `task` replaces `run_one` (the fault-injection tests use it)."""
    ex = execution if execution is not None else CampaignExecution()
    workers, scheduler, journal, resume = ex.workers, ex.scheduler, ex.journal, ex.resume
    no_worker_timeout_s = ex.no_worker_timeout_s
    n = spec.runs if runs is None else int(runs)
    if n < 1:
        raise SequenceError(f"--runs must be >= 1, got {n}")
    if resume and journal is None:
        raise SequenceError("--resume needs a journal (give --report DIR or --journal FILE)")
    t0 = time.perf_counter()
    j = journal_for(spec, journal) if journal is not None else None
    common: dict[str, Any] = {"journal": j, "resume": resume, "progress": progress}
    fn = task or run_one
    client = None
    try:
        if scheduler:
            client = runs_mod.connect_dask(scheduler, error=SequenceError)
            outcome, mode = runs_mod.run_all(fn, spec.to_dict(), n, mode="dask", client=client,
                                             no_worker_timeout_s=no_worker_timeout_s, **common), "dask"
        elif workers <= 1:
            outcome, mode = runs_mod.run_all(fn, spec.to_dict(), n, mode="serial", **common), "serial"
        else:
            outcome, mode = (runs_mod.run_all(fn, spec.to_dict(), n, mode="pool", workers=workers, **common),
                             f"pool-{workers}")
    finally:
        if client is not None:
            client.close(timeout=5)
    out = summarize(spec, _rows(outcome, n), mode=mode, wall_s=time.perf_counter() - t0)
    out["requested_runs"] = n
    out["stopped"] = outcome.stopped
    if journal is not None:
        out["journal"] = str(journal)
    return out
