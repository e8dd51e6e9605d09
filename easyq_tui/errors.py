"""Errors a user can cause. The CLI prints them as one line and exits with code 2."""

from __future__ import annotations


class EasyqError(Exception):
    """Bad input from a person: arguments, files, names. Shown as one line, exit code 2."""


class SceneError(EasyqError):
    """An unknown scene name or a broken scene definition."""


class SessionError(EasyqError):
    """A session file that cannot be used (corrupt, truncated, foreign, newer schema)."""


class PoolError(EasyqError):
    """A pool that cannot be built or does not match what a session expects."""


class EasyqWarning(UserWarning):
    """Something a person should know that does not stop the command (a rank-deficient psi).
    The CLI prints it as one line on stderr: `easyq CMD: warning: ...`."""
