"""The user's own config folder: where per-user state such as tokens is kept; and the cache
folder (:func:`cache_root`), where what is built once is kept (the spaces, the speller's
index, the pronouncing dictionary's compact copy).

``platformdirs`` gives the folder the OS expects (``%APPDATA%\\kansei-face`` on Windows,
``~/Library/Application Support/kansei-face`` on macOS, ``~/.config/kansei-face`` on Linux);
``KANSEI_CONFIG_DIR`` overrides it. Secrets are written owner-only where the OS supports
it, and never logged — messages name the file, not what is in it.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path
from typing import Final

import platformdirs

from streamer.errors import ConfigError

__all__ = ["APP_NAME", "ENV_CACHE_DIR", "MIN_TOKEN_BYTES", "REMOTE_TOKEN", "TOKEN_ENV",
           "cache_root", "check_token", "config_dir", "make_token", "read_secret",
           "secret_path", "token_elsewhere", "write_secret"]

APP_NAME: Final = "kansei-face"
#: Longest secret read back (a token file that grew is not a token).
_MAX_SECRET: Final = 4096
#: The secret holding the token remote clients present (``--allow-remote``).
REMOTE_TOKEN: Final = "remote-token"
#: The environment variable that gives the remote token instead of the file.
TOKEN_ENV: Final = "KANSEI_TOKEN"
#: Shortest remote token taken: 128 bits, as :func:`make_token` makes.
MIN_TOKEN_BYTES: Final = 16
#: The environment variable that overrides the cache folder.
ENV_CACHE_DIR: Final = "KANSEI_CACHE_DIR"


def config_dir() -> Path:
    override = os.environ.get("KANSEI_CONFIG_DIR")
    if override:
        return Path(override)
    # appauthor=False: no "<author>\<app>" nesting on Windows; roaming: a Windows user's
    # settings follow them (the documented %APPDATA%\kansei-face).
    return Path(platformdirs.user_config_dir(APP_NAME, appauthor=False, roaming=True))


def cache_root() -> Path:
    """``$KANSEI_CACHE_DIR`` or the per-user cache directory of kansei-face."""
    override = os.environ.get(ENV_CACHE_DIR)
    if override:
        return Path(override).expanduser()
    # appauthor=False: %LOCALAPPDATA%\kansei-face\Cache on Windows, not kansei-face twice.
    return Path(platformdirs.user_cache_dir(APP_NAME, appauthor=False))


def secret_path(name: str) -> Path:
    """Where secret ``name`` is kept."""
    return _secret_path(name)


def _secret_path(name: str) -> Path:
    if not name.replace("-", "").replace("_", "").isalnum():
        raise ValueError(f"bad secret name {name!r}")
    return config_dir() / f"{name}.secret"


def read_secret(name: str) -> str | None:
    """The stored secret ``name``, or None if there is none (or it is unreadable)."""
    path = _secret_path(name)
    try:
        with path.open("rb") as f:
            data = f.read(_MAX_SECRET + 1)
    except OSError:
        return None
    try:
        value = data.decode("utf-8").strip()
    except UnicodeDecodeError:
        return None
    return value if value and len(data) <= _MAX_SECRET else None


def write_secret(name: str, value: str) -> Path:
    """Store ``value`` as secret ``name`` (owner-only), atomically; the file's path. A file
    that already holds ``value`` is left alone (no write for a secret that did not change)."""
    path = _secret_path(name)
    if read_secret(name) == value:
        return path
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(value + "\n")
        os.replace(tmp, path)
    except OSError as exc:
        raise ConfigError(f"cannot store a secret in {path.parent}: {exc.strerror or exc} "
                          "(set KANSEI_CONFIG_DIR to a writable folder)") from None
    return path


def make_token() -> str:
    """A new random token (URL-safe, 128 bits)."""
    return secrets.token_urlsafe(MIN_TOKEN_BYTES)


def check_token(token: str, where: str) -> str:
    """``token`` if it is long enough to guess at no better than 1 in 2¹²⁸; else a
    :class:`ConfigError` saying how to get a good one."""
    size = len(token.encode("utf-8"))
    if size < MIN_TOKEN_BYTES:
        raise ConfigError(
            f"the remote token in {where} is {size} bytes; at least {MIN_TOKEN_BYTES} are "
            f"needed (delete {secret_path(REMOTE_TOKEN)} and start again to have one made, "
            f"or set {TOKEN_ENV} to a longer one)")
    return token


def token_elsewhere(given: str) -> ConfigError:
    """The error for a token given where others can read it (a flag, a config file)."""
    return ConfigError(
        f"{given} is not taken: other users can read it there. Put the token in "
        f"{secret_path(REMOTE_TOKEN)} or set {TOKEN_ENV}; with neither, one is made and kept "
        "in that file")
