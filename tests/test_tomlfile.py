"""The one TOML reader: a run's --config and a scenario fail alike, in one line, on the same damaged input."""

from __future__ import annotations

from pathlib import Path

import pytest

from covert_sumo.cli import main


@pytest.mark.parametrize("data, needle", [
    (b"\xef\xbb\xbfseed = 1\n", "byte-order mark"),
    (b"seed = \xff\n", "not UTF-8 text"),
    (b"seed = = 1\n", "not valid TOML"),
])
@pytest.mark.parametrize("command", ["run", "batch"])
def test_damaged_toml_is_one_line_naming_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str], data: bytes,
                                                   needle: str, command: str) -> None:
    file = tmp_path / "bad.toml"
    file.write_bytes(data)
    argv = ["run", "--config", str(file), "--out", str(tmp_path / "out")] if command == "run" else \
        ["batch", str(file), "--out", str(tmp_path / "out")]
    assert main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and str(file) in err[0] and needle in err[0], err
    assert not (tmp_path / "out").exists()
