"""The command line's last line of defence: errors become one line and an exit code, never a traceback."""

from __future__ import annotations


def test_a_reader_that_goes_away_is_not_an_internal_error(monkeypatch, capsys, tmp_path):
    """`sgpg regress ... | head -1`: the pipe closes under the output; sgpg stops quietly (exit 0), no crash log."""
    import eval.cli.commands as commands
    from eval.cli import main

    def closed_pipe(args):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(commands, "cmd_regress", closed_pipe)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    assert main(["regress", "--baseline", "b.json", "--run", str(tmp_path)]) == 0
    assert "internal error" not in capsys.readouterr().err and not list(tmp_path.glob("sgpg-error-*"))
