"""Where a sequence's `scene:` points: a built-in simulator scene, or a .yaml scene file beside the sequence.

One rule for `vtt validate` and the dry-run, so a sequence that validates is one the dry-run will load,
and neither ever opens a file such as /etc/passwd because a sequence named it.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

from tracker.errors import SequenceError

SCENE_SUFFIXES = (".yaml", ".yml")


def is_file_reference(scene: str) -> bool:
    """A scene given as a file (it has a folder part or a YAML suffix) rather than a built-in name."""
    return "/" in scene or "\\" in scene or Path(scene).suffix.lower() in SCENE_SUFFIXES


def scene_file(scene: str, base_dir: Path | None) -> Path:
    """The scene file that `scene` names, relative to `base_dir` (the sequence's folder; else the current
    folder) unless absolute. SequenceError when it is not .yaml/.yml or not an existing regular file."""
    p = Path(scene)
    if p.suffix.lower() not in SCENE_SUFFIXES:
        raise SequenceError(f"scene file {scene!r} must end in .yaml or .yml (a simulator scene file)")
    candidate = (base_dir or Path.cwd()) / p
    try:
        if candidate.is_file():
            return candidate
    except (OSError, ValueError):
        pass
    raise SequenceError(f"scene file {scene!r}: no such file (looked in {base_dir or Path.cwd()})")


def built_in_scenes() -> list[str]:
    from tracker.sim.scene import list_scenes  # the simulator is loaded only when a scene is looked up

    return [str(getattr(s, "name", s)) for s in list_scenes()]


def resolve_scene(scene: object, base_dir: Path | None) -> str:
    """What to hand `tracker.sim.scene.load_scene`: a built-in name, or the path of a checked scene file."""
    text = str(scene or "")
    if is_file_reference(text):
        return str(scene_file(text, base_dir))
    names = built_in_scenes()
    if text not in names:
        raise SequenceError(f"unknown scene {text!r} (built-in scenes: {', '.join(names)}; or a .yaml scene file "
                            "relative to the sequence)")
    return text


@functools.lru_cache(maxsize=8)
def cached_scene(name_or_path: str, mtime: float) -> Any:
    """A built simulator scene, memoised per scene name or resolved file path and its modification time:
    building one costs about a second, and a dry-run asks for it three times (the validator's slope
    advice, the flight rules' terrain, the run's world). Scenes are frozen, so sharing one is safe."""
    from tracker.sim.scene import load_scene

    return load_scene(name_or_path)


def shared_scene(name_or_path: str | Path) -> Any:
    """`cached_scene` of a built-in scene name or a scene file, under the key the validator and the flight
    rules use (the resolved file, a built-in name's shipped YAML, and its modification time)."""
    from importlib import resources as importlib_resources

    path = Path(name_or_path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        path = Path(str(importlib_resources.files("tracker.sim") / "scenes")) / f"{name_or_path}.yaml"
    try:
        return cached_scene(str(path.resolve()), path.stat().st_mtime)
    except OSError:
        return cached_scene(str(name_or_path), 0.0)  # load_scene names what is missing
