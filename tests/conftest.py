"""Test-wide settings: a private pool cache and sessions folder, headless MuJoCo rendering."""

from __future__ import annotations

import os
import tempfile

# Set before anything imports easyq_tui.locations or mujoco.
os.environ.setdefault("EASYQ_CACHE_DIR", tempfile.mkdtemp(prefix="easyq-test-cache-"))
os.environ.setdefault("EASYQ_SESSIONS_DIR", tempfile.mkdtemp(prefix="easyq-test-sessions-"))
os.environ.setdefault("MUJOCO_GL", "egl")
