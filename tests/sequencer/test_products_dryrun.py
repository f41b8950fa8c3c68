"""Scenes built from products (sequencer/product_scene.py, resolved as kind "products" and built by
sequencer/world.py): the file checks, and sol1100_approach dry-run end to end on the world built from
the default scene's rendered pair."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest
import yaml

from sequencer.product_scene import is_products_scene
from sequencer.scene_ref import resolve_scene
from sequencer.world import scene_world
from tracker.errors import SceneError

REPO = Path(__file__).resolve().parents[2]


def load_world(path: Path):
    """The world a sequence beside the scene file would fly in (the one resolver and builder)."""
    ref = resolve_scene(path.name, path.parent)
    assert ref.kind == "products"
    return scene_world(ref)


def _scene_file(folder: Path, products: dict, **extra) -> Path:
    path = folder / "products_scene.yaml"
    path.write_text(yaml.safe_dump({"format_version": 1, "name": "from_products", "products": products, **extra}))
    return path


def test_products_scene_fields_are_checked_by_name(tmp_path: Path):
    (tmp_path / "l.img").write_bytes(b"x")
    (tmp_path / "r.img").write_bytes(b"x")
    assert is_products_scene(_scene_file(tmp_path, {"left": "l.img", "right": "r.img"}))
    with pytest.raises(SceneError, match="exactly one of right"):
        is_products_scene(_scene_file(tmp_path, {"left": "l.img", "right": "r.img", "xyz": "r.img"}))
    with pytest.raises(SceneError, match=r"products\.right: no such file"):
        is_products_scene(_scene_file(tmp_path, {"left": "l.img", "right": "missing.img"}))
    with pytest.raises(SceneError, match="unknown field products.mesh"):
        is_products_scene(_scene_file(tmp_path, {"left": "l.img", "mesh": "r.img"}))
    with pytest.raises(SceneError, match="unknown field rocks"):
        is_products_scene(_scene_file(tmp_path, {"left": "l.img", "right": "r.img"}, rocks={}))
    with pytest.raises(SceneError, match="not a PDS3 product"):
        load_world(_scene_file(tmp_path, {"left": "l.img", "right": "r.img"}))
    bomb = tmp_path / "bomb.yaml"  # the guarded reader: no alias expansion
    bomb.write_text("a: &a [1, 1]\nb: &b [*a, *a]\nproducts: {left: l.img, right: r.img}\n")
    with pytest.raises(SceneError, match="not a valid YAML scene file"):
        is_products_scene(bomb)
    assert not is_products_scene("default")


@pytest.fixture(scope="module")
def pair(tmp_path_factory) -> dict:
    from web.cli import main

    out = tmp_path_factory.mktemp("pair")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["render", "default", "--out", str(out), "--xyz", "--json"]) == 0
    data = json.loads(buf.getvalue())
    data["dir"] = out
    return data


@pytest.mark.slow
def test_sol1100_approach_succeeds_on_the_world_built_from_the_rendered_pair(pair: dict):
    from sequencer.dryrun import load_and_run

    folder = Path(pair["dir"])
    _scene_file(folder, {"left": Path(pair["left"]).name, "right": Path(pair["right"]).name})
    seq = yaml.safe_load((REPO / "sequences" / "sol1100_approach.yaml").read_text())
    seq["scene"] = "products_scene.yaml"
    (folder / "sol1100_products.yaml").write_text(yaml.safe_dump(seq, sort_keys=False))
    # the world's sun is the labels' own: the site's latitude, the season and the sky
    from tracker.sim.scene import load_scene

    world, truth = load_world(folder / "products_scene.yaml").sun, load_scene("default").sun
    assert (world.latitude_deg, world.optical_depth) == pytest.approx((truth.latitude_deg, truth.optical_depth))
    assert world.solar_longitude_deg == pytest.approx(truth.solar_longitude_deg, abs=1e-6)
    assert world.elevation_deg == pytest.approx(truth.elevation_deg, abs=0.1)
    with pytest.raises(SceneError, match="unknown field sun.latitude; allowed: latitude_deg"):
        load_world(_scene_file(folder, {"left": Path(pair["left"]).name, "right": Path(pair["right"]).name},
                               sun={"latitude": -2.0}))
    _scene_file(folder, {"left": Path(pair["left"]).name, "right": Path(pair["right"]).name})
    result = load_and_run(folder / "sol1100_products.yaml", seed=0)
    assert result.scene == "from_products"
    assert result.status == "SUCCESS", result.events
    ups = result.updates
    assert len(ups) >= 15 and not any(u.lost for u in ups), [u.message for u in ups if u.lost]
    assert any("baked into the terrain" in e for e in result.events)
    # the ground between the rover and the first stereo pixels (about 2.5 m ahead) was never seen
    assert any("WARNING: driving onto unknown terrain" in e for e in result.events)
    assert result.final_distance_to_target_m < 2.5


@pytest.mark.slow
def test_a_scene_from_the_left_image_and_its_xyz_rdr(pair: dict):
    from tracker.sim.product_world import ProductScene

    folder = Path(pair["dir"])
    path = folder / "xyz_scene.yaml"
    path.write_text(yaml.safe_dump({"format_version": 1, "name": "from_xyz",
                                    "products": {"left": Path(pair["left"]).name, "xyz": Path(pair["xyz"]).name}}))
    scene = load_world(path)
    assert isinstance(scene, ProductScene) and scene.name == "from_xyz"
    # the true XYZ of the target's neighbourhood makes the target's ground: within a few cm of the truth
    assert abs(float(scene.terrain.surface_z_m(10.0, 0.4)) - (-0.44)) < 0.1


def test_a_world_from_perseverance_records_is_refused_by_name(tmp_path: Path, realworld_data_dir: Path):
    """A raw-image record gives no rover attitude; a products world is built in the site frame."""
    import shutil

    names = {}
    for eye, stem in (("left", "NLF_0670_0726421423_362ECM_N0320604NCAM08111_01_095J01"),
                      ("right", "NRF_0731_0731848568_991ECM_N0361610NCAM12731_04_195J01")):
        for suffix in (".png", "-metadata.json"):
            shutil.copy(realworld_data_dir / f"{stem}{suffix}", tmp_path / f"{stem}{suffix}")
        names[eye] = f"{stem}.png"
    with pytest.raises(SceneError, match=r"field products\.left: .*NLF_0670.*gives no rover attitude"):
        load_world(_scene_file(tmp_path, names))
