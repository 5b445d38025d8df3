"""Reading a TOML file with every way it can fail turned into a :class:`ConfigError`.

``tomllib.load`` decodes the bytes itself, so a file that is not UTF-8 raises a bare
:class:`UnicodeDecodeError` next to its own ``TOMLDecodeError``; callers kept forgetting the
first one and ``kansei serve --config binary.file`` printed a traceback.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from streamer.errors import ConfigError

__all__ = ["read_toml"]


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """The parsed table of ``path``; ``what`` names the file in messages ("config", ...)."""
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{what} {path} is not UTF-8 text (bad byte at offset {exc.start})"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{what} {path} is not valid TOML: {exc}") from None
