"""Terrain accuracy over several rovers' pairs, as the terrain tests report it: each seed's range-relative
errors (`ground.terrain.range_relative_errors`) and coverage printed, then the pool of every seed."""

from __future__ import annotations

import numpy as np

from ground.terrain import range_relative_errors


class PooledAccuracy:
    """Range-relative errors and coverage gathered seed by seed (`add`), then pooled (`pooled`)."""

    def __init__(self) -> None:
        self.rel: list[np.ndarray] = []
        self.n_near = 0
        self.n_ok = 0

    def add(self, seed: int, xyz_m: np.ndarray, valid: np.ndarray, truth_m: np.ndarray, near: np.ndarray,
            camera_c_m: np.ndarray, pixels: str = "ground pixels") -> None:
        """One seed: the stereo XYZ and its valid mask against the truth on the `near` pixels (one frame)."""
        rel = range_relative_errors(xyz_m, valid & near, truth_m, near, camera_c_m)
        ok = int(np.count_nonzero(valid & near))
        n = int(np.count_nonzero(near))
        print(f"\nseed {seed}: median {100 * np.median(rel):.2f} %, p90 {100 * np.percentile(rel, 90):.2f} %, "
              f"coverage {100 * ok / n:.1f} % of {n} {pixels}")
        self.rel.append(rel)
        self.n_near += n
        self.n_ok += ok

    def pooled(self, seeds: tuple[int, ...]) -> tuple[np.ndarray, float]:
        """(every seed's errors, the pooled coverage), printed."""
        pool = np.concatenate(self.rel)
        coverage = self.n_ok / self.n_near
        print(f"pooled over seeds {seeds}: median {100 * np.median(pool):.2f} %, p90 "
              f"{100 * np.percentile(pool, 90):.2f} %, coverage {100 * coverage:.1f} %")
        return pool, coverage
