"""Level files: every shipped level validates; bad input gives one clear line."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from sandbox.world.errors import LevelError
from sandbox.world.level import Level, apply_override, load_level, validate_level
from tests.conftest import BASE_LEVEL, ROOT, merge, shipped_level_paths


@pytest.mark.parametrize("path", shipped_level_paths(), ids=lambda p: p.stem)
def test_shipped_levels_validate(path: Path) -> None:
    level = load_level(path)
    assert level.name == path.stem
    assert level.description


def test_paper_levels_are_shipped() -> None:
    names = {p.stem for p in shipped_level_paths()}
    for required in (
        "paper-line",
        "paper-circle",
        "paper-line-stones",
        "paper-circle-stones",
        "paper-line-large-error",
        "paper-circle-large-error",
        "figure-eight",
        "spline-rocks",
    ):
        assert required in names


BAD: list[tuple[dict[str, Any], str, str]] = [
    ({"robot": {"mas_kg": 1.0}}, "robot.mas_kg", "unknown key"),
    ({"robot": {"mass_kg": -0.5}}, "robot.mass_kg", "greater than 0"),
    ({"robot": {"wheel_radius_m": 0.0}}, "robot.wheel_radius_m", "greater than 0"),
    ({"start": {"x_m": 5.0}}, "start", "outside"),
    ({"start": {"y_m": "high"}}, "start.y_m", "valid number"),
    ({"timing": {"control_hz": 33.0}}, "timing", "whole multiple"),
    ({"trajectory": {"kind": "circle", "center_m": [1, 1]}}, "trajectory.radius_m", "missing"),
    (
        {"stones": [{"kind": "rock", "x_m": 1.0, "y_m": 1.0, "colour": "red"}]},
        "stones[0].colour",
        "unknown key",
    ),
    ({"stones": [{"kind": "bump", "x_m": 9.0, "y_m": 1.0}]}, "stones[0]", "outside"),
    ({"criteria": {"settle_after_s": -1}}, "criteria.settle_after_s", "greater than or equal"),
    ({"robot": {"com_offset_x_m": 0.2}}, "robot.com_offset_x_m", "outside the tracks' support"),
]


@pytest.mark.parametrize(("extra", "key", "expected"), BAD, ids=[b[1] for b in BAD])
def test_bad_levels_name_file_key_and_expectation(
    extra: dict[str, Any], key: str, expected: str
) -> None:
    raw = merge(BASE_LEVEL, extra)
    with pytest.raises(LevelError) as info:
        validate_level(raw, source="levels/bad.toml")
    message = str(info.value)
    assert message.startswith(f"levels/bad.toml: {key}: "), message
    assert expected in message
    assert "\n" not in message


def test_missing_top_level_field() -> None:
    raw = dict(BASE_LEVEL)
    del raw["trajectory"]
    with pytest.raises(LevelError, match="trajectory: missing required field"):
        validate_level(raw, source="x.toml")


def test_bad_toml_and_missing_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n", encoding="utf-8")
    with pytest.raises(LevelError, match=r"bad\.toml: invalid TOML"):
        load_level(bad)
    with pytest.raises(LevelError, match="no such level file"):
        load_level(tmp_path / "nope.toml")


def test_overrides_set_nested_and_indexed_fields() -> None:
    raw = merge(BASE_LEVEL, {"stones": [{"kind": "bump", "x_m": 1.0, "y_m": 1.0}]})
    apply_override(raw, "robot.com_offset_x_m=0.02")
    apply_override(raw, "stones.0.x_m=1.5")
    apply_override(raw, "trajectory.kind=circle")
    level_raw = merge(raw, {"trajectory": {"center_m": [1.2, 1.2], "radius_m": 0.5}})
    del level_raw["trajectory"]["start_m"]
    del level_raw["trajectory"]["heading_deg"]
    level = validate_level(level_raw)
    assert level.robot.com_offset_x_m == 0.02
    assert level.stones[0].x_m == 1.5
    assert level.trajectory.kind == "circle"


def test_override_errors() -> None:
    raw = merge(BASE_LEVEL, {"stones": []})
    with pytest.raises(LevelError, match="KEY=VALUE"):
        apply_override(raw, "robot.mass_kg")
    with pytest.raises(LevelError, match=r"stones\.3: expected an index below 0"):
        apply_override(raw, "stones.3.x_m=1")
    apply_override(raw, "robot.mass_kgg=1")
    with pytest.raises(LevelError, match=r"robot\.mass_kgg: unknown key"):
        validate_level(raw)


def test_levels_are_frozen() -> None:
    level = validate_level(BASE_LEVEL)
    with pytest.raises(ValueError, match="frozen"):
        level.robot.mass_kg = 2.0  # type: ignore[misc]


def test_docs_levels_md_is_current() -> None:
    """docs/levels.md is generated from the schema; it must document every field."""
    from sandbox.outputs.docs import level_reference

    assert (ROOT / "docs" / "levels.md").read_text(encoding="utf-8") == level_reference()


def test_every_field_has_a_description() -> None:
    from sandbox.outputs.docs import SECTIONS

    for _, model, _ in SECTIONS:
        for name, info in model.model_fields.items():
            if model is Level and name in (
                "arena",
                "robot",
                "timing",
                "sensor",
                "controller",
                "criteria",
                "kinematic",
                "start",
                "trajectory",
            ):
                continue
            assert info.description, f"{model.__name__}.{name} has no description"
