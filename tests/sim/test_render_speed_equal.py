"""The renderer's speed-ups change no pixel: images, per-pixel truth and exposures of fixed views, seeds and
noise draws are bit for bit those of the renderer at eb34cef, held as SHA-256 digests, one set for each
path Embree takes on the CPU (AVX2, AVX-512: their hit distances differ in the last bits).

The views cover every path a pixel takes: the dry-run's downlinked 161 x 161 subframe pairs (error
sources, ICER) in three scenes, full frames, the rover's own body and its shadow, the truth without
shading, a visual-odometry camera and the CAHVORE front Hazcams. A change that moves a pixel on purpose
prints the new digests with

    PYTHONPATH=. python tests/sim/test_render_speed_equal.py

and says in its commit by how much and why the pixels moved (on a CPU of each path).
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tracker.sim.hazcam import HazcamRig
from tracker.sim.render import Renderer, benchmark_render, look_at_target
from tracker.sim.rig import SimRig
from tracker.sim.scene import load_scene

# printed by this file's __main__ from the renderer of eb34cef, on a CPU where Embree runs its AVX2 path
DIGESTS: dict[str, str] = {
    "default/downlinked_subframe/left/image": "9a9f60ea7fe5748f69b8",
    "default/downlinked_subframe/left/object_id": "e24c894bd35fad40ea77",
    "default/downlinked_subframe/left/range_m": "7caa2e91e5960d721386",
    "default/downlinked_subframe/left/in_shadow": "22838733b294b6c5bf8c",
    "default/downlinked_subframe/left/exposure": "e1937b148a72c91d1957",
    "default/downlinked_subframe/right/image": "2149dfcd5275296000a5",
    "default/downlinked_subframe/right/object_id": "0365bf174ba375d35e8c",
    "default/downlinked_subframe/right/range_m": "dc6546b26e507cf4f800",
    "default/downlinked_subframe/right/in_shadow": "6f539583b7455a0a3d66",
    "default/downlinked_subframe/right/exposure": "16b1df0015fbc6f55cf7",
    "default/subframe/left/image": "4ff6ff57f46470e8b975",
    "default/subframe/left/object_id": "aa51f380631cf09958be",
    "default/subframe/left/range_m": "add17d4d5da6e05761f9",
    "default/subframe/left/in_shadow": "0c6fabb4d2d75bf14f4c",
    "default/subframe/left/exposure": "334dfe941fef0b857e23",
    "default/subframe/right/image": "f144e7ff9f5f1734e05c",
    "default/subframe/right/object_id": "07e1ad98a66e0e97a437",
    "default/subframe/right/range_m": "bde9e28fb9245c20e310",
    "default/subframe/right/in_shadow": "28e1519f5ad3871a671c",
    "default/subframe/right/exposure": "d7c1ae986caf209282dc",
    "default/body_subframe/left/image": "5249b5e7af4c3474e19b",
    "default/body_subframe/left/object_id": "74ac7907cdbe68288139",
    "default/body_subframe/left/range_m": "13bdf07f004a4e14c260",
    "default/body_subframe/left/in_shadow": "15d9904ec555575b9fd6",
    "default/body_subframe/left/exposure": "2f8701b6d375f8cfc011",
    "default/body_subframe/right/image": "9aed75364c183457395d",
    "default/body_subframe/right/object_id": "f32ead01fe19cf10897a",
    "default/body_subframe/right/range_m": "611bf8f555252ff1baf9",
    "default/body_subframe/right/in_shadow": "8ce34340dc9220042c0c",
    "default/body_subframe/right/exposure": "836f803d003d52f4e609",
    "default/downlinked_full/left/image": "b033a0984faa700d3b10",
    "default/downlinked_full/left/object_id": "84fc908c221ec2c9b261",
    "default/downlinked_full/left/range_m": "67f6dd314d6307d27c8e",
    "default/downlinked_full/left/in_shadow": "8fb580d7e9da55d792a2",
    "default/downlinked_full/left/exposure": "da73b3debd17a7f8617c",
    "default/downlinked_full/right/image": "15adb5bbb053a01241c2",
    "default/downlinked_full/right/object_id": "c562611f013a8ae0d73c",
    "default/downlinked_full/right/range_m": "a3258ab1f2bb9ce21c73",
    "default/downlinked_full/right/in_shadow": "39c1e77f065a2e244ac3",
    "default/downlinked_full/right/exposure": "da73b3debd17a7f8617c",
    "default/truth/left/object_id": "aa51f380631cf09958be",
    "default/truth/left/range_m": "add17d4d5da6e05761f9",
    "default/truth/left/in_shadow": "0c6fabb4d2d75bf14f4c",
    "default/truth/right/object_id": "07e1ad98a66e0e97a437",
    "default/truth/right/range_m": "bde9e28fb9245c20e310",
    "default/truth/right/in_shadow": "28e1519f5ad3871a671c",
    "default/vo_camera": "cfe413547d833744f2fc",
    "default/hazcam/left/image": "9fee1640ba59b410b688",
    "default/hazcam/left/object_id": "e6c628477a080f81d0d1",
    "default/hazcam/left/range_m": "f77dade159793169a8e1",
    "default/hazcam/left/in_shadow": "f4bc6155d0c0b68a69c5",
    "default/hazcam/left/exposure": "da73b3debd17a7f8617c",
    "default/hazcam/right/image": "e65e137377049f992c34",
    "default/hazcam/right/object_id": "1aa6493516f64c0a74a6",
    "default/hazcam/right/range_m": "450503ae4bdbd3b05886",
    "default/hazcam/right/in_shadow": "05fe92370053c1aa2b79",
    "default/hazcam/right/exposure": "da73b3debd17a7f8617c",
    "shadow_fault/downlinked_subframe/left/image": "2eea1678fd2db518bae7",
    "shadow_fault/downlinked_subframe/left/object_id": "a7cadd89bb46cd390615",
    "shadow_fault/downlinked_subframe/left/range_m": "9e49c886cbb4f05e9a0f",
    "shadow_fault/downlinked_subframe/left/in_shadow": "83080a5a9b395e378203",
    "shadow_fault/downlinked_subframe/left/exposure": "976e52563228d4151dc8",
    "shadow_fault/downlinked_subframe/right/image": "13db5f5cd6a13898f6a6",
    "shadow_fault/downlinked_subframe/right/object_id": "aef45e8be179bd8d23db",
    "shadow_fault/downlinked_subframe/right/range_m": "42b47e8eed10fedbf7b0",
    "shadow_fault/downlinked_subframe/right/in_shadow": "ffa285b8a82cdd6cb4d1",
    "shadow_fault/downlinked_subframe/right/exposure": "ccaea410eb50b4e2e552",
    "shadow_fault/subframe/left/image": "538ca9d90faa8463f1b4",
    "shadow_fault/subframe/left/object_id": "2114e4df1c94b949d048",
    "shadow_fault/subframe/left/range_m": "f27e2dd25136d49c674b",
    "shadow_fault/subframe/left/in_shadow": "04e7220db72567923c73",
    "shadow_fault/subframe/left/exposure": "71cb612ff96d57eb9131",
    "shadow_fault/subframe/right/image": "b3868b16f99765f1aeda",
    "shadow_fault/subframe/right/object_id": "4da8377ed0573b72bf13",
    "shadow_fault/subframe/right/range_m": "1b5bad8a787663f91914",
    "shadow_fault/subframe/right/in_shadow": "9d077938e9545168587a",
    "shadow_fault/subframe/right/exposure": "f94018923860e8405e99",
    "shadow_fault/body_subframe/left/image": "eb38480beb908801950f",
    "shadow_fault/body_subframe/left/object_id": "1ccd0198e13cf7c03878",
    "shadow_fault/body_subframe/left/range_m": "4f48f22d8d1a47178c10",
    "shadow_fault/body_subframe/left/in_shadow": "84f9125805b59ccd6b61",
    "shadow_fault/body_subframe/left/exposure": "022e23ffb5f666418c78",
    "shadow_fault/body_subframe/right/image": "e84b0b617868c1fbab2f",
    "shadow_fault/body_subframe/right/object_id": "3cde791b5008241bd466",
    "shadow_fault/body_subframe/right/range_m": "5ae3f73af41412941afe",
    "shadow_fault/body_subframe/right/in_shadow": "6463d0af5384b1f010f7",
    "shadow_fault/body_subframe/right/exposure": "7a04e25e3a734413abbc",
    "shadow_fault/downlinked_full/left/image": "8826e7c28ed04fb34eeb",
    "shadow_fault/downlinked_full/left/object_id": "b661b847b4b1d7c7c8b0",
    "shadow_fault/downlinked_full/left/range_m": "eb654f2a7789d5e22b3e",
    "shadow_fault/downlinked_full/left/in_shadow": "51ad353d38dea4728d1f",
    "shadow_fault/downlinked_full/left/exposure": "da73b3debd17a7f8617c",
    "shadow_fault/downlinked_full/right/image": "5308cd76e6a879f6cea1",
    "shadow_fault/downlinked_full/right/object_id": "559e5c51c1a75f271825",
    "shadow_fault/downlinked_full/right/range_m": "6cb9ae5a0d5950f17c2f",
    "shadow_fault/downlinked_full/right/in_shadow": "085e645d2d26b62b2d3e",
    "shadow_fault/downlinked_full/right/exposure": "da73b3debd17a7f8617c",
    "shadow_fault/truth/left/object_id": "2114e4df1c94b949d048",
    "shadow_fault/truth/left/range_m": "f27e2dd25136d49c674b",
    "shadow_fault/truth/left/in_shadow": "04e7220db72567923c73",
    "shadow_fault/truth/right/object_id": "4da8377ed0573b72bf13",
    "shadow_fault/truth/right/range_m": "1b5bad8a787663f91914",
    "shadow_fault/truth/right/in_shadow": "9d077938e9545168587a",
    "shadow_fault/vo_camera": "ae0c2b6720dfb7798024",
    "sol992_driveby/downlinked_subframe/left/image": "5fb3a62541dcec53df68",
    "sol992_driveby/downlinked_subframe/left/object_id": "68a9bbee68042ccfe683",
    "sol992_driveby/downlinked_subframe/left/range_m": "3de505aef8b66a498925",
    "sol992_driveby/downlinked_subframe/left/in_shadow": "3d08fab9a821cbbf7f4f",
    "sol992_driveby/downlinked_subframe/left/exposure": "969a4803ced6df08f709",
    "sol992_driveby/downlinked_subframe/right/image": "dd79dc372252510117e9",
    "sol992_driveby/downlinked_subframe/right/object_id": "838d92661d86297cc4e8",
    "sol992_driveby/downlinked_subframe/right/range_m": "8d53a117484816e86410",
    "sol992_driveby/downlinked_subframe/right/in_shadow": "a76364870da6515675fe",
    "sol992_driveby/downlinked_subframe/right/exposure": "0e110c37fd8a802b438a",
    "sol992_driveby/subframe/left/image": "880fe6a215255fe43d45",
    "sol992_driveby/subframe/left/object_id": "720391f23643f4d868ff",
    "sol992_driveby/subframe/left/range_m": "fba038d7551fbfffe2e4",
    "sol992_driveby/subframe/left/in_shadow": "867cf456078a445ccb3c",
    "sol992_driveby/subframe/left/exposure": "0df4e163d9bb211aea6e",
    "sol992_driveby/subframe/right/image": "b3801cfb8b570b3a413c",
    "sol992_driveby/subframe/right/object_id": "c26aaf6a4e78f1753f02",
    "sol992_driveby/subframe/right/range_m": "cf71d9748bf30cdeeb42",
    "sol992_driveby/subframe/right/in_shadow": "816bf7522c498599e63d",
    "sol992_driveby/subframe/right/exposure": "2d20fcdb3a02bd17f6da",
    "sol992_driveby/body_subframe/left/image": "f3b9301f51028f248ec9",
    "sol992_driveby/body_subframe/left/object_id": "c96a60d7c5f603e12338",
    "sol992_driveby/body_subframe/left/range_m": "5f606e0905f3a86257f8",
    "sol992_driveby/body_subframe/left/in_shadow": "acd0aa46671d00f410ec",
    "sol992_driveby/body_subframe/left/exposure": "c80d12f0e585363ab7ca",
    "sol992_driveby/body_subframe/right/image": "06cc6905d5bad051a871",
    "sol992_driveby/body_subframe/right/object_id": "c60bf4292a17b4d6e8b1",
    "sol992_driveby/body_subframe/right/range_m": "c8cb75212cd56b4dc5b7",
    "sol992_driveby/body_subframe/right/in_shadow": "22b422add1e6de9d9737",
    "sol992_driveby/body_subframe/right/exposure": "4030348244cf8520bdcc",
    "sol992_driveby/truth/left/object_id": "720391f23643f4d868ff",
    "sol992_driveby/truth/left/range_m": "fba038d7551fbfffe2e4",
    "sol992_driveby/truth/left/in_shadow": "867cf456078a445ccb3c",
    "sol992_driveby/truth/right/object_id": "c26aaf6a4e78f1753f02",
    "sol992_driveby/truth/right/range_m": "cf71d9748bf30cdeeb42",
    "sol992_driveby/truth/right/in_shadow": "816bf7522c498599e63d",
    "sol992_driveby/vo_camera": "d45e3cb6d522cda7e389",
}

# the same renderer (eb34cef) on a CPU with AVX-512 (an AMD EPYC of family 26): Embree takes its AVX-512 path
# there, whose hit distances differ from the AVX2 path's in the last bits, and the ranges and the pixels
# shaded from them with them; every other array is the AVX2 path's
AVX512_DIGESTS: dict[str, str] = {
    "default/downlinked_subframe/left/image": "c1b1c4a8d3d388bbaf88",
    "default/downlinked_subframe/left/range_m": "8cddd537f139310d0e08",
    "default/downlinked_subframe/right/image": "ff4db2b7336c2e0e2719",
    "default/downlinked_subframe/right/range_m": "1cc6e55650fd9749887c",
    "default/subframe/left/image": "c48bf3466f5c5dee5a33",
    "default/subframe/left/range_m": "15669d51c209bb84c22b",
    "default/subframe/right/image": "f3b120d4eade92bf9cad",
    "default/subframe/right/range_m": "14993b6b2441ce9a2aca",
    "default/body_subframe/left/image": "3160668940769db9dc9b",
    "default/body_subframe/left/range_m": "cf639c0b87f47e79a610",
    "default/body_subframe/right/image": "c2a9bd08f515632cfd6d",
    "default/body_subframe/right/range_m": "ed05880c819f6c827468",
    "default/downlinked_full/left/image": "21c4ec33b7f80085daee",
    "default/downlinked_full/left/range_m": "88b23d151e0421673405",
    "default/downlinked_full/right/image": "1bc0f0c92e1ef81246ce",
    "default/downlinked_full/right/range_m": "a8ad7f948a1150502fe7",
    "default/truth/left/range_m": "15669d51c209bb84c22b",
    "default/truth/right/range_m": "14993b6b2441ce9a2aca",
    "default/vo_camera": "d025542657a0b5a917b6",
    "default/hazcam/left/image": "7d7d07b79120394ed261",
    "default/hazcam/left/range_m": "292b37b7109f57711e39",
    "default/hazcam/right/image": "9e4e3745a8b339b82292",
    "default/hazcam/right/range_m": "b324bec86f9de2703ba3",
    "shadow_fault/downlinked_subframe/left/image": "040488bf1116de52211a",
    "shadow_fault/downlinked_subframe/left/range_m": "b4bdbcc32adddd4c9a8e",
    "shadow_fault/downlinked_subframe/right/range_m": "ffcaaf048bba45724857",
    "shadow_fault/subframe/left/image": "f550faeb26070b8b593c",
    "shadow_fault/subframe/left/range_m": "f1dd5dc971627f7a64e6",
    "shadow_fault/subframe/right/image": "3b1d376f7b7e29bafc17",
    "shadow_fault/subframe/right/range_m": "be9abbce7f8572ae7d82",
    "shadow_fault/body_subframe/left/image": "92f1a19741d09d84441f",
    "shadow_fault/body_subframe/left/range_m": "d1979a219014fd0ea12c",
    "shadow_fault/body_subframe/right/image": "436c72e44b9ab99e1836",
    "shadow_fault/body_subframe/right/range_m": "f4f8aca1594d02e17768",
    "shadow_fault/downlinked_full/left/image": "ec3f352e74472c0f358b",
    "shadow_fault/downlinked_full/left/range_m": "1dfcd129e79e63db0db9",
    "shadow_fault/downlinked_full/right/image": "fca68445def526214a6f",
    "shadow_fault/downlinked_full/right/range_m": "61dbf8be0cdb7ee89437",
    "shadow_fault/truth/left/range_m": "f1dd5dc971627f7a64e6",
    "shadow_fault/truth/right/range_m": "be9abbce7f8572ae7d82",
    "shadow_fault/vo_camera": "5d9c21d5f942683744b0",
    "sol992_driveby/downlinked_subframe/left/image": "3b1ecdb83e91acd27f16",
    "sol992_driveby/downlinked_subframe/left/range_m": "2bad66fce994b922f8fd",
    "sol992_driveby/downlinked_subframe/right/image": "6c24b0b567c292b7676c",
    "sol992_driveby/downlinked_subframe/right/range_m": "2e99aa487c7c908bc55f",
    "sol992_driveby/subframe/left/image": "59dcfe5702d901f424c2",
    "sol992_driveby/subframe/left/range_m": "0ab3e79b2ba8424ca5f7",
    "sol992_driveby/subframe/right/image": "2b724d2c2cd2c5562bfe",
    "sol992_driveby/subframe/right/range_m": "cc3f8f0d6f257937aad3",
    "sol992_driveby/body_subframe/left/image": "2fe4538c05b03848572c",
    "sol992_driveby/body_subframe/left/range_m": "b50609d91d74c1b4fc92",
    "sol992_driveby/body_subframe/right/image": "79713549ee0a8a278527",
    "sol992_driveby/body_subframe/right/range_m": "f0fc0038eb3377cf62c5",
    "sol992_driveby/truth/left/range_m": "0ab3e79b2ba8424ca5f7",
    "sol992_driveby/truth/right/range_m": "cc3f8f0d6f257937aad3",
    "sol992_driveby/vo_camera": "203742f853197cda0ca4",
}
#: the CPU flags Embree 4 needs for its AVX-512 path (its "AVX512SKX" ISA)
AVX512_FLAGS = frozenset({"avx512f", "avx512dq", "avx512cd", "avx512bw", "avx512vl"})

SCENES = ("default", "shadow_fault", "sol992_driveby")
FULL_FRAME_SCENES = ("default", "shadow_fault")
# the left subframe centre and the right's, where the rover's deck meets the ground (shadow_fault's head
# turned back at az 2.0, el -0.6 rad)
BODY_VIEW = (2.0, -0.6, ((500.0, 480.0), (480.0, 480.0), 161))


def cpu_flags() -> frozenset[str]:
    """This machine's CPU flags (Linux /proc/cpuinfo; empty elsewhere)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return frozenset()
    for line in text.splitlines():
        if line.startswith("flags"):
            return frozenset(line.split(":", 1)[1].split())
    return frozenset()


def reference_digests() -> dict[str, str]:
    """The digests eb34cef's renderer gives on the Embree path this CPU takes (AVX-512 or AVX2)."""
    flags = cpu_flags()
    if AVX512_FLAGS <= flags:
        return {**DIGESTS, **AVX512_DIGESTS}
    if "avx2" in flags:
        return DIGESTS
    pytest.skip("no reference digests for this CPU's Embree path (neither AVX2 nor AVX-512): "
                f"print them with eb34cef's renderer ({__file__}'s __main__ on that tree)")


def digest(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a)
    return hashlib.sha256(f"{a.dtype.str}{a.shape}".encode() + a.tobytes()).hexdigest()[:20]


def _target_subframe(renderer: Renderer, T: Any, az: float, el: float) -> tuple[Any, Any, int]:
    left, right = renderer.mast.cameras(az, el)
    p_rover = T.inverse().apply(renderer.scene.target.p_site_m)
    return (tuple(left.project_one(p_rover)[:2]), tuple(right.project_one(p_rover)[:2]), 161)


def _image_arrays(name: str, pair: Any) -> Iterator[tuple[str, np.ndarray]]:
    for eye, img in zip(("left", "right"), pair, strict=True):
        yield f"{name}/{eye}/image", img.image
        yield f"{name}/{eye}/object_id", img.truth.object_id
        yield f"{name}/{eye}/range_m", img.truth.range_m
        yield f"{name}/{eye}/in_shadow", img.truth.in_shadow
        yield f"{name}/{eye}/exposure", np.array(img.exposure)


def render_cases(scene_name: str) -> dict[str, np.ndarray]:
    """Every array the views of one scene give, by name."""
    scene = load_scene(scene_name)
    renderer = Renderer(scene)
    T = scene.rover_start
    az, el = look_at_target(scene, T, renderer.mast)
    subframe = _target_subframe(renderer, T, az, el)
    rig = SimRig.build(scene, 0, renderer=renderer)
    out = dict(_image_arrays("downlinked_subframe",
                             rig.render_pair(T, az, el, subframe=subframe, image_index=3, downlink=True)))
    out.update(_image_arrays("subframe", renderer.render_pair(T, az, el, subframe=subframe, image_index=0)))
    b_az, b_el, b_sub = BODY_VIEW
    out.update(_image_arrays("body_subframe", renderer.render_pair(T, b_az, b_el, subframe=b_sub, image_index=5)))
    if scene_name in FULL_FRAME_SCENES:
        out.update(_image_arrays("downlinked_full", rig.render_pair(T, az, el, image_index=1, downlink=True)))
    for eye, truth in zip(("left", "right"), renderer.render_truth(T, az, el, subframe=subframe), strict=True):
        out[f"truth/{eye}/object_id"] = truth.object_id
        out[f"truth/{eye}/range_m"] = truth.range_m
        out[f"truth/{eye}/in_shadow"] = truth.in_shadow
    vo = rig.renderer.mast.cameras(0.1, -0.7)[0].downsampled(4)
    out["vo_camera"] = rig.renderer.render_camera(T, vo, 0.1, -0.7, image_index=9,
                                                  ifov_rad=4.0 / renderer.mast.focal_px)
    if scene_name == "default":
        out.update(_image_arrays("hazcam", HazcamRig.build(scene, 0, renderer=renderer).render_pair(
            T, image_index=2, downlink=True)))
    return {f"{scene_name}/{k}": v for k, v in out.items()}


@pytest.mark.parametrize("scene_name", SCENES)
def test_rendered_arrays_are_bit_for_bit_those_of_eb34cef(scene_name: str) -> None:
    got = {k: digest(v) for k, v in render_cases(scene_name).items()}
    want = {k: v for k, v in reference_digests().items() if k.startswith(f"{scene_name}/")}
    assert set(got) == set(want)
    changed = sorted(k for k in got if got[k] != want[k])
    assert not changed, f"{len(changed)} of {len(got)} arrays changed: {changed}"


if __name__ == "__main__":
    for name in SCENES:
        for key, value in render_cases(name).items():
            print(f'    "{key}": "{digest(value)}",')


def test_render_benchmark_gives_the_least_cpu_time_beside_the_median_wall_time(default_renderer) -> None:
    r = benchmark_render(repeats=2, full_repeats=1, renderer=default_renderer)
    for name in ("render_subframe_pair", "embree_subframe_pair", "render_full_frame_pair", "embree_full_frame_pair"):
        assert 0 < r[f"{name}_cpu_ms"] < 60_000 and r[f"{name}_ms"] > 0
    assert r["render_subframe_cpu_vs_embree"] == r["render_subframe_pair_cpu_ms"] / r["embree_subframe_pair_cpu_ms"]
    assert r["render_full_frame_cpu_vs_embree"] > 1.0  # shading, shadows and noise cost more than the first hits
