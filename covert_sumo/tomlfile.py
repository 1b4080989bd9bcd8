"""Reading a TOML input file (a run's ``--config``, a scenario): one reader, one-line errors.

A missing or unreadable file is an :class:`~covert_sumo.errors.InputFileError`, text that is not
UTF-8 or not TOML a :class:`~covert_sumo.errors.ConfigError`; each names the file and what was
expected. A UTF-8 byte-order mark, which tomllib refuses, is named as such.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any

from .errors import ConfigError, InputFileError

BOM = "\ufeff"


def read_toml(path: str | os.PathLike[str], what: str, example: str) -> tuple[str, dict[str, Any]]:
    """(text, data) of the TOML file ``path``; ``what`` (e.g. "scenario file") and ``example`` go in the errors."""
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputFileError(f"{file}: {what} not found; expected an existing TOML file ({example})") from None
    except UnicodeDecodeError as exc:
        raise InputFileError(f"{file}: not UTF-8 text ({exc.reason} at byte {exc.start}); expected a TOML "
                             f"{what} ({example})") from None
    except OSError as exc:
        raise InputFileError(f"{file}: cannot read {what} ({exc.strerror or exc}); expected a readable TOML "
                             "file") from None
    if text.startswith(BOM):
        raise ConfigError(f"{file}: starts with a UTF-8 byte-order mark, which TOML does not allow; expected the "
                          "file saved as UTF-8 without BOM")
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{file}: not valid TOML ({exc}); expected a {what} as in {example}") from None
