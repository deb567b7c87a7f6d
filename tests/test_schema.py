"""The one config mechanism (octarm_gym.schema): YAML keys keep their lines, and a pydantic
error becomes one line naming the file, the line and the key (with a "did you mean")."""

from __future__ import annotations

import pytest
from pydantic import Field, field_validator

from octarm_gym.schema import Schema, read_yaml, validate


class Inner(Schema):
    gain: float = Field(gt=0, description="a gain")
    steps: int = 1


class Top(Schema):
    name: str
    episodes: int = 1
    blocks: dict[str, Inner] = {}
    items: list[Inner] = []

    @field_validator("name")
    @classmethod
    def _known(cls, v: str) -> str:
        if v == "bad":
            raise ValueError("name must not be 'bad'")
        return v


TEXT = ("name: arm\n"          # 1
        "episodes: 2\n"        # 2
        "blocks:\n"            # 3
        "  a:\n"               # 4
        "    gain: 1.5\n"      # 5
        "  b:\n"               # 6
        "    gain: 2\n"        # 7
        "items:\n"             # 8
        "  - gain: 1.0\n"      # 9
        "  - {gain: 3.0, steps: 4}\n")  # 10


def error(tmp_path, text: str) -> str:
    path = tmp_path / "c.yaml"
    path.write_text(text)
    data, lines = read_yaml(path)
    with pytest.raises(ValueError) as info:
        validate(Top, data, str(path), lines)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}:")
    return message.removeprefix(f"{path}:")


def test_read_yaml_keeps_the_line_of_every_key(tmp_path):
    (tmp_path / "c.yaml").write_text(TEXT)
    data, lines = read_yaml(tmp_path / "c.yaml")
    assert data["blocks"]["b"] == {"gain": 2}
    assert lines[("episodes",)] == 2 and lines[("blocks", "b", "gain")] == 7
    assert lines[("items", "1")] == 10 and lines[("items", "1", "steps")] == 10
    cfg = validate(Top, data, "c.yaml", lines)
    assert cfg.blocks["b"].gain == 2.0 and cfg.items[1].steps == 4


def test_an_unknown_key_names_line_and_key_and_the_nearest_one(tmp_path):
    assert error(tmp_path, TEXT.replace("episodes: 2", "episdoes: 2")) == (
        "2: key 'episdoes': unknown key; did you mean 'episodes'?")
    assert error(tmp_path, TEXT.replace("    gain: 2\n", "    gain: 2\n    xyz: 1\n")) == (
        "8: key 'blocks.b.xyz': unknown key; allowed keys are ['gain', 'steps']")


def test_wrong_values_name_line_and_key(tmp_path):
    assert error(tmp_path, TEXT.replace("gain: 2\n", "gain: -2\n")) == (
        "7: key 'blocks.b.gain': Input should be greater than 0, got -2")
    assert error(tmp_path, TEXT.replace("steps: 4", "steps: true")) == (
        "10: key 'items.1.steps': Input should be a valid integer, got True")  # strict types
    assert error(tmp_path, TEXT.replace("name: arm", "name: bad")) == (
        "1: key 'name': name must not be 'bad'")  # a validator's own message
    assert error(tmp_path, TEXT.replace("    gain: 1.5\n", "    steps: 2\n")) == (
        "4: key 'blocks.a.gain': missing (a required key)")  # the line of the enclosing key


def test_data_without_a_file_still_names_the_key():
    with pytest.raises(ValueError, match=r"^space: key 'blocks.a': Input should be a valid"):
        validate(Top, {"name": "x", "blocks": {"a": 3}}, "space")


def test_a_key_the_file_does_not_have_gets_no_line(tmp_path):
    (tmp_path / "c.yaml").write_text("# a comment\nepisodes: 2\n")
    data, lines = read_yaml(tmp_path / "c.yaml")
    with pytest.raises(ValueError, match=r"c.yaml: key 'name': missing \(a required key\)$"):
        validate(Top, data, str(tmp_path / "c.yaml"), lines)  # not line 1, nor line 2
    data["episodes"] = "x"  # a value from elsewhere (an override) at a key the file has
    with pytest.raises(ValueError, match=r"c.yaml:2: key 'episodes'"):
        validate(Top, {**data, "name": "a"}, str(tmp_path / "c.yaml"), lines)


def test_shaped_keeps_the_data_and_names_the_keys_of_its_schema():
    from typing import Annotated, Any

    from octarm_gym.schema import Shaped

    class Outer(Schema):
        inner: Annotated[dict[str, Any] | None, Shaped(Inner)] = None

    assert Outer.model_validate({"inner": {"gain": 2}}).inner == {"gain": 2}  # as written
    with pytest.raises(ValueError, match=r"^o: key 'inner.gian': unknown key; did you mean "
                                         r"'gain'\?$"):
        validate(Outer, {"inner": {"gian": 2}}, "o")
