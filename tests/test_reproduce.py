"""The reproduce pipeline's bookkeeping: stages complete once, are skipped on a re-run, refuse unknown names."""

from __future__ import annotations

import json

import pytest

from assistive_teleop.cli import main
from assistive_teleop.errors import ConfigError
from assistive_teleop.reproduce import ReproduceCommand, _Stages, reproduce


def test_a_completed_stage_is_skipped_and_a_failed_one_reruns(tmp_path):
    st = _Stages(tmp_path)
    calls = []

    def work():
        calls.append(1)
        return {"value": 3}

    assert st.run("corpus", work)["value"] == 3
    assert st.run("corpus", work)["value"] == 3
    assert calls == [1]
    assert json.loads((tmp_path / "stages" / "corpus.json").read_text())["value"] == 3

    def boom():
        raise RuntimeError("killed half-way")

    with pytest.raises(RuntimeError):
        st.run("pretrain", boom)
    assert st.done("pretrain") is None  # no marker: the next run starts the stage again
    assert not (tmp_path / "stages" / "pretrain.json.tmp").exists()


def test_unknown_stage_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="unknown stage"):
        reproduce(ReproduceCommand(out=tmp_path, stages=("corpus", "magic")))


def test_cli_reports_project_errors_without_a_traceback(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["reproduce", "--out", str(tmp_path), "--stages", "magic"])
    assert e.value.code == 2
    assert "error: unknown stage(s) ['magic']" in capsys.readouterr().err
