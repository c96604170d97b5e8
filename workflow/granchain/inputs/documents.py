"""TOML documents a user gives (scene files, materials files), read or refused
on one line naming the option and the file."""

from __future__ import annotations

import tomllib
from pathlib import Path

from ..errors import InputError


def read(path, option: str) -> dict:
    """The TOML document at ``path``; InputError on ``option`` if it cannot be
    read, is not UTF-8 text or is not valid TOML."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except OSError as exc:
        raise InputError(option, str(path), f"cannot be read ({exc.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(option, str(path), f"is not valid TOML ({exc})") from None
