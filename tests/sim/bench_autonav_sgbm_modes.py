"""Autonav's stereo map of flat ground, per SGBM mode, against the truth: the rock world of
`tests/sim/rock_world.py` (the default scene's MER error sources), mapped with the 8-path MODE_HH that
full frames use and with the 5-path MODE_SGBM that the 256 px wedges use (`DenseStereoParams.eight_paths`).
A benchmark: it prints, it checks nothing.

    python tests/sim/bench_autonav_sgbm_modes.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from tests.sim.rock_world import build_rock_world, flat_ground_errors  # noqa: E402


def main() -> int:
    print("mode                        cells  median (cm, site +Z down)  RMS (cm)")
    for label, eight in (("8-path MODE_HH", True), ("5-path MODE_SGBM (wedges)", False)):
        with tempfile.TemporaryDirectory() as tmp:
            scene, _, rover, hmap = build_rock_world(Path(tmp), eight_paths=eight)
        err, _ = flat_ground_errors(scene, rover, hmap)
        print(f"{label:26s}  {len(err):5d}  {100 * np.median(err):+24.2f}  {100 * np.sqrt(np.mean(err ** 2)):8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
