"""The scene-product cache: a cached pair is reused only for the same scene and the same simulator code."""

from __future__ import annotations

import dataclasses

from ground import scene_products
from tracker.sim.scene import load_scene


def test_the_cache_key_follows_the_scene_and_the_simulator_code(monkeypatch) -> None:
    scene = load_scene("default")
    key = scene_products._scene_key(scene, 0)
    assert key.startswith("default-") and key == scene_products._scene_key(scene, 0)
    assert scene_products._scene_key(scene, 1) != key
    dusty = dataclasses.replace(scene, sun=dataclasses.replace(scene.sun, optical_depth=1.2))
    assert scene_products._scene_key(dusty, 0) != key
    # another version of the renderer or the rocks (any file of the tracker package) renders anew
    monkeypatch.setattr(scene_products, "_simulator_fingerprint", lambda: "another-simulator")
    assert scene_products._scene_key(scene, 0) != key


def test_the_simulator_fingerprint_is_a_digest_of_the_tracker_package() -> None:
    fp = scene_products._simulator_fingerprint()
    assert len(fp) == 16 and int(fp, 16) >= 0
    assert fp == scene_products._simulator_fingerprint()
