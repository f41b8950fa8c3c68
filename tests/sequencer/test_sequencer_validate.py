"""Validation: every rule fires on a sequence built for it, never on the good one, all issues at once."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

import sequencer.validate as validate_mod
from sequencer.dictionary import Dictionary
from sequencer.issues import Issue, SequenceValidationError
from sequencer.sequence import load_sequence, sequence_from_dict
from sequencer.validate import check_file, check_text, require_valid, validate_sequence
from sequencer.yamlio import dump_yaml

Doc = dict[str, Any]


def _cmd(doc: Doc, mnemonic: str) -> Doc:
    return next(c for c in doc["commands"] if c["cmd"] == mnemonic)


def _goto_args(doc: Doc) -> Doc:
    return _cmd(doc, "MOB_GOTO_VTT")["args"]


def _insert(index: int, command: Doc) -> Callable[[Doc], None]:
    return lambda doc: doc["commands"].insert(index, command)


def _set(path: Callable[[Doc], Doc], key: str, value: Any) -> Callable[[Doc], None]:
    def mutate(doc: Doc) -> None:
        path(doc)[key] = value
    return mutate


def _header(key: str, value: Any) -> Callable[[Doc], None]:
    def mutate(doc: Doc) -> None:
        doc[key] = value
    return mutate


def _chain(*fns: Callable[[Doc], None]) -> Callable[[Doc], None]:
    def mutate(doc: Doc) -> None:
        for fn in fns:
            fn(doc)
    return mutate


def _move_update_first(doc: Doc) -> None:
    update = _cmd(doc, "VTT_UPDATE")
    doc["commands"].remove(update)
    doc["commands"].insert(0, update)
    doc["commands"].remove(_cmd(doc, "MOB_GOTO_VTT"))


# (id, mutation, severity, command, field, text the message must contain)
RULES: list[tuple[str, Callable[[Doc], None], str, str | None, str | None, str]] = [
    ("unknown_command", _insert(0, {"cmd": "VTT_UPDTE"}), "error", "VTT_UPDTE", "cmd", "did you mean VTT_UPDATE"),
    ("qualified_mnemonic", _insert(0, {"cmd": "VTT.VTT_CLEAR"}), "error", "VTT.VTT_CLEAR", "cmd",
     "without its component: VTT_CLEAR"),
    ("missing_required", _insert(0, {"cmd": "MOB_DRIVE_ARC", "args": {"distance_m": 1.0}}), "error",
     "MOB_DRIVE_ARC", "radius_m", "required argument is missing"),
    ("unknown_argument", _set(_goto_args, "stepfraction", 0.1), "error", "MOB_GOTO_VTT", "stepfraction",
     "did you mean step_fraction? (allowed: goal_x_m, goal_y_m"),
    ("int_for_bool", _set(_goto_args, "continue_on_failure", 1), "error", "MOB_GOTO_VTT", "continue_on_failure",
     "expects true or false, got 1 (an integer)"),
    ("float_for_int", _set(_goto_args, "max_steps", 3.5), "error", "MOB_GOTO_VTT", "max_steps",
     "expects an integer, got 3.5"),
    ("bool_for_float", _set(_goto_args, "goal_x_m", True), "error", "MOB_GOTO_VTT", "goal_x_m",
     "expects a number, got true (a boolean)"),
    ("string_for_number", _set(_goto_args, "goal_tolerance_m", "0.3"), "error", "MOB_GOTO_VTT",
     "goal_tolerance_m", "expects a number, got '0.3' (a string)"),
    ("out_of_range", _set(_goto_args, "step_fraction", 0.7), "error", "MOB_GOTO_VTT", "step_fraction",
     "0.7 is above the maximum 0.5 (allowed 0.01..0.5)"),
    ("out_of_range_units", _set(_goto_args, "goal_tolerance_m", 9.0), "error", "MOB_GOTO_VTT", "goal_tolerance_m",
     "(allowed 0.05..5.0 m)"),
    ("pixel_off_image", _insert(1, {"cmd": "VTT_DESIGNATE_IMAGE", "args": {
        "x_px": 1024.0, "y_px": 10.0, "pma_az_deg": 0.0, "pma_el_deg": -20.0, "range_m": 8.0}}), "error",
     "VTT_DESIGNATE_IMAGE", "x_px", "above the maximum 1023.0 (allowed 0.0..1023.0 px)"),
    ("bad_enum", _set(_goto_args, "drive_mode", "FAST"), "error", "MOB_GOTO_VTT", "drive_mode",
     "'FAST' is not one of BLIND|VISODOM|AUTONAV"),
    ("bad_time_tag", _set(lambda d: _cmd(d, "VTT_UPDATE"), "time", "+0:10"), "error", "VTT_UPDATE", "time",
     "must be '+HH:MM:SS'"),
    ("number_time_tag", _set(lambda d: _cmd(d, "VTT_UPDATE"), "time", 10), "error", "VTT_UPDATE", "time",
     "quote it"),
    ("format_version", _header("format_version", 2), "error", None, "format_version", "format_version 1"),
    ("format_version_missing", lambda d: d.pop("format_version"), "error", None, "format_version", "is missing"),
    ("sol_range", _header("sol", -1), "error", None, "sol", "-1 is outside the allowed range 0..10000"),
    ("sol_type", _header("sol", "1100"), "error", None, "sol", "expects an integer sol number"),
    ("name_missing", lambda d: d.pop("name"), "error", None, "name", "is missing"),
    ("scene_type", _header("scene", 12), "error", None, "scene", "must be a scene name or file path"),
    ("start_time", _header("start_time", "2026-347 10:00"), "error", None, "start_time", "not a UTC time"),
    ("local_solar_time", _header("local_solar_time", "25:00:00"), "error", None, "local_solar_time",
     "00:00:00..23:59:59"),
    ("dictionary_version", _header("dictionary_version", "0.9.0"), "warning", None, "dictionary_version",
     "written for dictionary '0.9.0'"),
    ("vtt_before_designation", _move_update_first, "error", "VTT_UPDATE", None, "before any target designation"),
    ("goto_before_designation", lambda d: d["commands"].remove(_cmd(d, "VTT_DESIGNATE_SITE")), "error",
     "MOB_GOTO_VTT", None, "before any target designation"),
    ("look_at_without_target", _insert(0, {"cmd": "IMG_NAVCAM_ACQUIRE", "args": {"look_at_target": True}}),
     "error", "IMG_NAVCAM_ACQUIRE", None, "cannot look at the target before any target designation"),
    ("step_fraction_warning", _set(_goto_args, "step_fraction", 0.3), "warning", "MOB_GOTO_VTT", "step_fraction",
     "0.3 is above the advised maximum 0.2: with template magnification 100 % of images were tracked"),
    ("set_params_step_warning", _set(lambda d: _cmd(d, "VTT_SET_PARAMS")["args"], "step_fraction", 0.25),
     "warning", "VTT_SET_PARAMS", "step_fraction", "5.7 deg"),
    ("goal_on_target_relative", _chain(_set(_goto_args, "goal_x_m", 0.3), _set(_goto_args, "goal_y_m", 0.1)),
     "error", "MOB_GOTO_VTT", "goal_x_m", "the rover would drive onto the rock"),
    ("goal_on_site_target", _chain(_set(_goto_args, "goal_frame", "SITE"), _set(_goto_args, "goal_x_m", 10.2),
                                   _set(_goto_args, "goal_y_m", 0.3)),
     "error", "MOB_GOTO_VTT", "goal_x_m", "site-frame target of VTT_DESIGNATE_SITE"),
    ("move_before_first_update", _insert(2, {"cmd": "MOB_DRIVE_STRAIGHT", "args": {"distance_m": 1.0}}),
     "warning", "MOB_DRIVE_STRAIGHT", None, "do not move the rover between target selection and VTT"),
    ("update_after_clear", lambda d: d["commands"].append({"cmd": "VTT_UPDATE"}), "error", "VTT_UPDATE", None,
     "cleared by VTT_CLEAR"),
    ("time_backwards", _set(lambda d: _cmd(d, "IMG_PANCAM_ACQUIRE"), "time", "2026-347T10:04:00"), "error",
     "IMG_PANCAM_ACQUIRE", "time", "goes backwards"),
    ("time_before_relative_offsets", _set(lambda d: _cmd(d, "VTT_UPDATE"), "time", "2026-347T10:00:03"), "error",
     "VTT_UPDATE", "time", "plus 5 s of relative time tags"),
    ("params_refused_together", _chain(
        _set(lambda d: _cmd(d, "VTT_SET_PARAMS")["args"], "template_size_px", 41),
        _set(lambda d: _cmd(d, "VTT_SET_PARAMS")["args"], "template_store_size_px", 21)),
     "error", "VTT_SET_PARAMS", None, "template_store_size_px must be at least template_size_px"),
    ("zero_radius_arc", lambda d: d["commands"].append({"cmd": "MOB_DRIVE_ARC",
                                                         "args": {"distance_m": 1.0, "radius_m": 0.0}}),
     "error", "MOB_DRIVE_ARC", "radius_m", "0 is not an arc"),
    ("ignored_pointing", _set(lambda d: _cmd(d, "IMG_PANCAM_ACQUIRE")["args"], "pma_az_deg", 45.0), "warning",
     "IMG_PANCAM_ACQUIRE", "pma_az_deg", "ignored: look_at_target"),
    ("failure_tolerance_unused", _chain(_set(_goto_args, "continue_on_failure", False),
                                        _set(_goto_args, "failure_goal_tolerance_m", 3.0)),
     "warning", "MOB_GOTO_VTT", "failure_goal_tolerance_m", "has no effect"),
    ("failure_tolerance_smaller", _set(_goto_args, "failure_goal_tolerance_m", 0.2), "warning", "MOB_GOTO_VTT",
     "failure_goal_tolerance_m", "should be larger"),
    ("string_with_newline", _set(lambda d: _cmd(d, "VTT_DESIGNATE_SITE")["args"], "target_name", "a\nb"), "error",
     "VTT_DESIGNATE_SITE", "target_name", "non-printable character"),
    ("no_commands", _header("commands", []), "warning", None, "commands", "no commands"),
]


def _issues(doc: Doc, dictionary: Dictionary, *, check_scene: bool = False) -> list[Issue]:
    """Validate via YAML text, so line numbers exist as they would for a planner's file."""
    _, issues = check_text(dump_yaml(doc), dictionary, path="case.yaml", check_scene=check_scene)
    return issues


def test_the_good_sequence_has_no_issue_at_all(valid_path: Path, dictionary: Dictionary) -> None:
    seq, issues = check_file(valid_path, dictionary, check_scene=True)
    assert seq is not None
    assert issues == [], [str(i) for i in issues]


@pytest.mark.parametrize("rule_id, mutate, severity, command, fld, text", RULES, ids=[r[0] for r in RULES])
def test_each_rule_fires_on_its_case(rule_id: str, mutate: Callable[[Doc], None], severity: str,
                                     command: str | None, fld: str | None, text: str, valid_doc: Doc,
                                     dictionary: Dictionary) -> None:
    mutate(valid_doc)
    issues = _issues(valid_doc, dictionary)
    hits = [i for i in issues if text in i.message and i.command == command and i.field == fld]
    assert hits, f"{rule_id}: expected {severity} on {command}.{fld} ~ {text!r}; got {[str(i) for i in issues]}"
    assert all(i.severity == severity for i in hits)
    assert all(i.path == "case.yaml" and i.line is not None for i in hits)


def test_issue_text_names_file_line_command_field_and_severity(valid_doc: Doc, dictionary: Dictionary) -> None:
    _goto_args(valid_doc)["step_fraction"] = 0.7
    text = dump_yaml(valid_doc)
    line = next(n for n, s in enumerate(text.splitlines(), 1) if "step_fraction: 0.7" in s)
    _, issues = check_text(text, dictionary, path="seq.yaml", check_scene=False)
    assert [str(i) for i in issues] == [
        f"seq.yaml:{line}: MOB_GOTO_VTT.step_fraction: 0.7 is above the maximum 0.5 (allowed 0.01..0.5) [error]"]
    assert issues[0].to_dict()["line"] == line


def test_every_problem_is_reported_at_once(valid_doc: Doc, dictionary: Dictionary) -> None:
    args = _goto_args(valid_doc)
    args.update({"step_fraction": 0.7, "drive_mode": "FAST", "max_steps": 0, "bogus": 1})
    del args["goal_y_m"]
    valid_doc["sol"] = -5
    valid_doc["commands"].insert(0, {"cmd": "VTT_UPDTE"})
    issues = _issues(valid_doc, dictionary)
    fields = {(i.command, i.field) for i in issues if i.is_error}
    assert {("MOB_GOTO_VTT", "step_fraction"), ("MOB_GOTO_VTT", "drive_mode"), ("MOB_GOTO_VTT", "max_steps"),
            ("MOB_GOTO_VTT", "bogus"), ("MOB_GOTO_VTT", "goal_y_m"), (None, "sol"),
            ("VTT_UPDTE", "cmd")} <= fields


def test_errors_and_warnings_are_distinct(valid_doc: Doc, dictionary: Dictionary) -> None:
    _goto_args(valid_doc)["step_fraction"] = 0.3
    warn = _issues(valid_doc, dictionary)
    _goto_args(valid_doc)["step_fraction"] = 0.6
    err = _issues(valid_doc, dictionary)
    assert [i.severity for i in warn] == ["warning"] and [i.severity for i in err] == ["error"]
    assert "advised maximum 0.2" in warn[0].message and "maximum 0.5" in err[0].message


def test_plain_dict_from_the_web_ui_validates_without_lines(valid_doc: Doc, dictionary: Dictionary) -> None:
    _goto_args(valid_doc)["step_fraction"] = 0.7
    result = sequence_from_dict(valid_doc, path="<draft>")
    assert result.sequence is not None
    issues = validate_sequence(result.sequence, dictionary, check_scene=False)
    assert len(issues) == 1 and issues[0].line is None and str(issues[0]).startswith("<draft>: MOB_GOTO_VTT")


def test_require_valid_raises_with_the_issues(valid_doc: Doc, dictionary: Dictionary) -> None:
    _goto_args(valid_doc)["step_fraction"] = 0.7
    seq = sequence_from_dict(valid_doc).sequence
    assert seq is not None
    with pytest.raises(SequenceValidationError, match="step_fraction") as info:
        require_valid(seq, dictionary, check_scene=False)
    assert len(info.value.issues) == 1


# ------------------------------------------------------------------------------ scene-dependent rules
@pytest.fixture
def fake_scene_module(monkeypatch: pytest.MonkeyPatch) -> SimpleNamespace:
    """Stand-ins for the scenes the validator looks up (`sequencer.scene_ref`'s built-in names, the
    spec and the world of `sequencer.world`): two scenes, one flat and one on a 12 deg slope."""
    from sequencer import scene_ref
    from sequencer.timeline import SceneStart

    slopes = {"flat_site": (4.0, 1.5), "steep_site": (17.0, 12.0)}

    def scene_world(ref: Any) -> SimpleNamespace:
        max_deg, mean_deg = slopes[ref.path.stem]
        return SimpleNamespace(max_slope_deg=max_deg, mean_slope_deg=mean_deg)

    module = SimpleNamespace(list_scenes=lambda: sorted(slopes), scene_world=scene_world)
    monkeypatch.setattr(scene_ref, "built_in_scenes", module.list_scenes)
    monkeypatch.setattr(validate_mod, "scene_start_of", lambda ref: SceneStart(name=ref.path.stem, ref=ref))
    monkeypatch.setattr(validate_mod, "scene_world", scene_world)
    return module


def _blind_goto(doc: Doc, scene: str) -> Doc:
    doc["scene"] = scene
    doc["commands"].remove(_cmd(doc, "MOB_VISODOM_ENABLE"))
    return doc


def test_unknown_scene_is_an_error_with_a_suggestion(fake_scene_module: SimpleNamespace, valid_doc: Doc,
                                                     dictionary: Dictionary) -> None:
    valid_doc["scene"] = "flat_sit"
    issues = _issues(valid_doc, dictionary, check_scene=True)
    assert [i.field for i in issues] == ["scene"]
    assert "did you mean 'flat_site'?" in issues[0].message and "steep_site" in issues[0].message


def test_scene_file_path_is_accepted(fake_scene_module: SimpleNamespace, valid_doc: Doc, dictionary: Dictionary,
                                     tmp_path: Path) -> None:
    (tmp_path / "flat_site.yaml").write_text("name: flat_site\n", encoding="utf-8")
    valid_doc["scene"] = "flat_site.yaml"
    seq_path = tmp_path / "seq.yaml"
    seq_path.write_text(dump_yaml(valid_doc), encoding="utf-8")
    _, issues = check_file(seq_path, dictionary)
    assert issues == []


def test_visodom_off_on_a_slope_is_a_warning(fake_scene_module: SimpleNamespace, valid_doc: Doc,
                                             dictionary: Dictionary) -> None:
    issues = _issues(_blind_goto(valid_doc, "steep_site"), dictionary, check_scene=True)
    assert [(i.severity, i.field) for i in issues] == [("warning", "drive_mode")]
    assert "visual odometry off" in issues[0].message and "12.0 deg" in issues[0].message


def test_visodom_advice_is_quiet_on_flat_ground_or_with_visodom(fake_scene_module: SimpleNamespace,
                                                                valid_doc: Doc, dictionary: Dictionary) -> None:
    assert _issues(_blind_goto(valid_doc, "flat_site"), dictionary, check_scene=True) == []
    valid_doc["scene"] = "steep_site"
    _goto_args(valid_doc)["drive_mode"] = "VISODOM"
    assert _issues(valid_doc, dictionary, check_scene=True) == []


def test_a_scene_file_that_cannot_be_built_is_an_error_not_a_skipped_check(valid_doc: Doc, dictionary: Dictionary,
                                                                          tmp_path: Path,
                                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """A broken scene does not turn the scene checks off in silence: it is reported on `scene`."""
    (tmp_path / "broken.yaml").write_text("name: broken\nterrain: 5\n", encoding="utf-8")
    monkeypatch.chdir(tmp_path)  # the sequence (case.yaml) and its scene in one folder
    doc = _blind_goto(valid_doc, str(tmp_path / "broken.yaml"))
    issues = _issues(doc, dictionary, check_scene=True)
    assert [i.field for i in issues] == ["scene"] and "cannot be loaded" in issues[0].message


def test_real_slope_scene_gets_the_visodom_advice(valid_doc: Doc, dictionary: Dictionary) -> None:
    from tracker.sim.scene import list_scenes

    assert "sol1194_slope" in list_scenes()
    issues = _issues(_blind_goto(valid_doc, "sol1194_slope"), dictionary, check_scene=True)
    assert [(i.severity, i.field) for i in issues] == [("warning", "drive_mode")]


def test_loader_and_validator_issues_come_together_in_file_order(dictionary: Dictionary) -> None:
    text = ("format_version: 1\nname: n\nname: m\nsol: 99999\nscene: default\ncommands:\n"
            "  - cmd: VTT_UPDATE\n")
    _, issues = check_text(text, dictionary, path="x.yaml", check_scene=False)
    assert [i.line for i in issues] == sorted(i.line or 0 for i in issues)
    assert {"appears twice", "outside the allowed range", "before any target designation"} <= {
        next((k for k in ("appears twice", "outside the allowed range", "before any target designation")
              if k in i.message), "") for i in issues}
    assert load_sequence(text).sequence is not None
