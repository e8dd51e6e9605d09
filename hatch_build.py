"""Compile the first question's kernels when easyq is installed editable (`pip install -e .`).

numba compiles `best_pair`'s kernels and the posterior sampler on their first call: 6-9 s on a
2-core machine, which a fresh install would otherwise pay before its first question (issue 19).
This hook calls `acquisition.warm_up()` once at install time, in a child process of the build
environment, so numba's on-disk cache (`easyq_tui/__pycache__`, or NUMBA_CACHE_DIR if set) holds
them when `easyq run` starts, and compiles the search kernels ahead of time (`easyq_tui/_aot.py`:
a process's first search without loading numba's JIT, which takes ~1.8 s even from its cache).
Both are used only for the same source file and CPU (numba's cache also for its own version),
and recompiled otherwise, so this can make a first question faster but never different. A
wheel (not editable) would carry the cache of its build folder, which numba does not look at:
only editable installs compile here. EASYQ_NO_PRECOMPILE=1 skips it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from typing import Any

from hatchling.builders.hooks.plugin.interface import BuildHookInterface


class PrecompileKernels(BuildHookInterface):  # type: ignore[type-arg]
    PLUGIN_NAME = "custom"

    def initialize(self, version: str, build_data: dict[str, Any]) -> None:
        if version != "editable" or os.environ.get("EASYQ_NO_PRECOMPILE"):
            return
        env = {**os.environ, "PYTHONPATH": self.root}
        code = ("from easyq_tui import _aot, acquisition; acquisition.warm_up(); "
                "_aot.build()")
        start = time.perf_counter()
        try:
            subprocess.run([sys.executable, "-c", code], cwd=self.root, env=env, check=True,
                           timeout=900, capture_output=True, text=True)
        except (OSError, subprocess.SubprocessError) as e:
            # Not fatal: easyq compiles on the first question instead, as without this hook.
            detail = getattr(e, "stderr", None) or str(e)
            self.app.display_warning(f"easyq: kernels not precompiled: {detail.strip()[-300:]}")
            return
        self.app.display_info(f"easyq: compiled the search (ahead of time) and numba's cache "
                              f"in {time.perf_counter() - start:.0f} s")
