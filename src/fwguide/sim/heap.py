"""Keep freed NumPy temporaries in the heap instead of returning them to the OS.

Each engine step allocates a few dozen arrays of N floats and frees them again. With glibc's
default trim threshold the top of the heap is handed back to the kernel after each free, and the
next allocation page-faults it in again: at N = 10 000 that tripled the cost of a step on this
machine (benchmarks/engine.py). Raising M_TOP_PAD keeps 64 MiB in reserve. A no-op where the C
library is not glibc.
"""

from __future__ import annotations

import ctypes
import ctypes.util

M_TOP_PAD = -2
HEAP_RESERVE_BYTES = 64 * 1024 * 1024
_done = False


def reserve_heap() -> bool:
    """Apply the setting once per process; True if glibc accepted it."""
    global _done
    if _done:
        return True
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    _done = bool(mallopt(M_TOP_PAD, HEAP_RESERVE_BYTES))
    return _done
