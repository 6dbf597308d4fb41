"""The console script's help: what a new user reads first."""

from __future__ import annotations

import pytest

from assistive_teleop.cli import main, unwrap_help


def test_unwrap_help_joins_a_docstrings_wrapped_lines_and_keeps_its_paragraphs_and_lists() -> None:
    doc = """First line of a field's docstring
    (continued, indented as in a class body)
    on three lines.

    A second paragraph:
    - an item
    - another item
      wrapped
    1. a numbered one"""
    assert unwrap_help(doc) == (
        "First line of a field's docstring (continued, indented as in a class body) on three lines.\n"
        "\n"
        "A second paragraph:\n- an item\n- another item wrapped\n1. a numbered one"
    )


def test_eval_help_shows_each_options_docstring_unbroken(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "400")  # wide enough that rich wraps nothing itself
    with pytest.raises(SystemExit) as exit_:
        main(["eval", "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    # EvalCommand.through_event's docstring breaks after "if that" in the source.
    assert "through its first gripper change if that lies within its first N steps" in out
    assert "results.json records the whole config used" in out
