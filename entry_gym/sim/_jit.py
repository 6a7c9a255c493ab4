"""The one place numba is imported.

Every compiled kernel in :mod:`entry_gym.sim` is decorated with :func:`njit` from here, so the
compilation options (on-disk cache, no fastmath so results are bit-reproducible, error model) are
set once. Kernels take positional arguments only; defaults live in the config layer.
"""

from __future__ import annotations

import numba

#: Options shared by every kernel: cache compiled code on disk (first import after install pays
#: the compile once), keep IEEE semantics (``fastmath=False``) so same inputs give same bits,
#: and use numpy's error model (division by zero gives inf/nan, caught by explicit checks).
JIT_OPTIONS = {"cache": True, "fastmath": False, "error_model": "numpy", "nogil": True}


def njit(func):
    """Compile ``func`` with the project's numba options."""
    return numba.njit(**JIT_OPTIONS)(func)


__all__ = ["JIT_OPTIONS", "njit", "numba"]
