"""`best_pair`'s float32 kernels compiled ahead of time, for the first question of a process.

numba's JIT needs ~1.8 s in a new process to load even cached kernels (its import, and its
registries, which import scipy.linalg), and 6-9 s to compile them on a fresh install. An
editable install (hatch_build.py) also compiles `_kernels.strict_rows` and `weak_rows` for
float32 with numba's ahead-of-time compiler into `_kernels_aot*.so` beside this file, which
imports in ~0.2 s. `acquisition.best_pair` uses it until the JIT kernels are loaded (they
release the GIL, so their searches use every core; this module's hold it). The two are the
same source compiled by the same LLVM: their float32 values agree to ~1e-7 (not always to the
last bit: two compiles may vectorise a sum differently), far inside the tolerance that
`best_pair` rescores in float64, so both give the same pair (tests/unit/test_aot.py).

The module is used only if its stamp names the current `_kernels.py` (sha256) and this CPU
(it is compiled for the host's instruction set): an edited kernel, or a checkout copied to
another machine, falls back to the JIT.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
from collections.abc import Callable
from importlib.machinery import EXTENSION_SUFFIXES
from pathlib import Path
from typing import Any

MODULE = "_kernels_aot"
HERE = Path(__file__).resolve().parent
STAMP = HERE / f"{MODULE}.json"
_ARGS = ("b1, i8, f8, f8[:,::1], f8[::1], i8[::1], i8[::1], i8[::1], f8, f8[::1], i8[::1], "
         "i8[::1], i8[::1], f8[::1]")
SIGNATURES = {
    "strict_rows": f"i8(f4[:,:,::1], UniTuple(f4,7), i8, {_ARGS})",
    "weak_rows": f"i8(f4[:,:,::1], f4[:,::1], UniTuple(f4,7), {_ARGS})",
}
"""The exported kernels and their numba signatures (the arguments `best_pair` passes)."""

_loaded: dict[str, Any] = {}


def stamp() -> dict[str, str]:
    """What a compiled module must match: the kernels' source and this machine's CPU."""
    import llvmlite.binding as llvm

    source = hashlib.sha256((HERE / "_kernels.py").read_bytes()).hexdigest()
    return {"source_sha256": source, "cpu": llvm.get_host_cpu_name(),
            "cpu_features": llvm.get_host_cpu_features().flatten()}


def build(folder: Path = HERE) -> Path:
    """Compile the kernels into `folder` (~15 s); returns the extension's path."""
    import warnings

    from numba import pycc

    from easyq_tui import _kernels

    stamp_file = folder / f"{MODULE}.json"
    stamp_file.unlink(missing_ok=True)  # a build that fails leaves no stamp to trust
    cc: Any = pycc.CC(MODULE)  # type: ignore[attr-defined, no-untyped-call]
    cc.output_dir = str(folder)
    cc.target_cpu = "host"  # the SIMD width the JIT would use; the stamp pins the CPU
    for name, signature in SIGNATURES.items():
        cc.export(name, signature)(getattr(_kernels, name).py_func)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycc's pending deprecation: the JIT stays the fallback
        cc.compile()
    stamp_file.write_text(json.dumps(stamp()))
    return folder / (MODULE + EXTENSION_SUFFIXES[0])


def search_kernels() -> dict[str, Callable[..., int]] | None:
    """{"strict_rows": f, "weak_rows": f} from the compiled module, or None when there is none
    that matches (not built, stale, another CPU) or EASYQ_NO_AOT is set."""
    if "kernels" in _loaded:
        return _loaded["kernels"]  # type: ignore[no-any-return]
    kernels = None
    if not os.environ.get("EASYQ_NO_AOT") and STAMP.exists():
        try:
            matches = json.loads(STAMP.read_text()) == stamp()
            path = HERE / (MODULE + EXTENSION_SUFFIXES[0])  # this Python's build of it
            if matches and path.exists():
                spec = importlib.util.spec_from_file_location(f"easyq_tui.{MODULE}", path)
                if spec is not None and spec.loader is not None:
                    module = importlib.util.module_from_spec(spec)
                    spec.loader.exec_module(module)
                    kernels = {name: getattr(module, name) for name in SIGNATURES}
        except (OSError, ValueError, ImportError, AttributeError):
            kernels = None  # unreadable or foreign: the JIT compiles instead
    _loaded["kernels"] = kernels
    return kernels
