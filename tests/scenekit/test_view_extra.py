"""``scenekit view`` without its extra says, in one line, what to install."""

from __future__ import annotations

import sys

from scenekit.cli import EXIT_USAGE, main


def test_view_without_viser_names_the_extra(tmp_path, monkeypatch, capsys):
    (tmp_path / "report.json").write_text('{"objects": []}\n')
    monkeypatch.setitem(sys.modules, "viser", None)  # import viser fails: not installed
    assert main(["view", str(tmp_path)]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err == (
        "scenekit view: needs viser, which is not installed: pip install 'scenekit[view]'\n"
    )
