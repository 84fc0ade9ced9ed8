"""Configuration files users may write (scenarios, joy scripts) are read within limits: an
alias bomb or an oversized file is refused at once with one line, before anything is built."""

import pytest

from crawler_bringup.joy_script import JoyScriptError, load_joy_script
from crawler_model.config import MAX_YAML_ALIASES, MAX_YAML_BYTES, read_yaml
from crawler_model.scenario import ScenarioError, load_scenario


def _bomb() -> str:
    """A 'billion laughs': 9 levels of 9 aliases each, 9**9 leaves once expanded."""
    lines = ["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for i in range(1, 10):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    ("load", "error"), [(load_scenario, ScenarioError), (load_joy_script, JoyScriptError)]
)
def test_an_alias_bomb_is_refused_at_once(tmp_path, load, error):
    path = tmp_path / "bomb.yaml"
    path.write_text(_bomb())
    with pytest.raises(error, match=f"more than {MAX_YAML_ALIASES} aliases"):
        load(path)


def test_an_oversized_file_is_refused_and_a_few_aliases_are_fine(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text("x: " + "y" * MAX_YAML_BYTES + "\n")
    with pytest.raises(ValueError, match="more than the"):
        read_yaml(big)
    anchors = tmp_path / "anchors.yaml"
    anchors.write_text("a: &a [1, 2]\nb: *a\nc: *a\n")
    assert read_yaml(anchors) == {"a": [1, 2], "b": [1, 2], "c": [1, 2]}
