"""Where easyq finds its scene files and keeps its caches and sessions."""

from __future__ import annotations

import os
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def scenes_dir() -> Path:
    """The folder of MJCF files: the checkout's `scenes/`, or the copy inside a wheel."""
    checkout = _PACKAGE.parent / "scenes"
    if checkout.is_dir():
        return checkout
    return _PACKAGE / "_scenes"


def cache_dir() -> Path:
    """The pool cache: `$EASYQ_CACHE_DIR`, else the user cache directory."""
    override = os.environ.get("EASYQ_CACHE_DIR")
    if override:
        path = Path(override)
    else:
        import platformdirs

        path = Path(platformdirs.user_cache_dir("easyq"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def sessions_dir() -> Path:
    """Where new sessions are saved by default: `$EASYQ_SESSIONS_DIR`, else `./sessions`.

    Raises:
        EasyqError: the folder is missing and cannot be created (one line).
    """
    from easyq_tui.errors import EasyqError

    override = os.environ.get("EASYQ_SESSIONS_DIR")
    path = Path(override or "sessions")
    where = "EASYQ_SESSIONS_DIR" if override else "the sessions folder"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise EasyqError(f"cannot create {where} {path} "
                         f"({exc.strerror or exc.__class__.__name__})") from None
    if not path.is_dir():
        raise EasyqError(f"{where} {path} is not a folder")
    return path
