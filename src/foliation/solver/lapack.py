"""The two LAPACK routines of the Newton solver, ``dposv`` and ``dgesdd``, without the
start-up cost of ``scipy.linalg``.

``from scipy.linalg import lapack`` costs about 0.2 s of CPU in a fresh process (scipy 1.17:
``scipy.linalg`` imports scipy's array-API layer, which clones the numpy namespace and so
loads every lazily loaded numpy submodule, ``numpy.f2py`` and ``numpy.testing`` among them),
ten times the planning of a small manipulation problem. Both routines live in scipy's
compiled module ``scipy.linalg._flapack``, which needs numpy only: :func:`routines` loads it
from its file in scipy's ``linalg`` folder, without running ``scipy/linalg/__init__.py``.
They are the same compiled functions that :mod:`scipy.linalg.lapack` exports (same
library, same numbers). When ``scipy.linalg`` is already imported, or the file cannot be
found or loaded (another scipy layout), :func:`routines` takes them from
:mod:`scipy.linalg.lapack` itself.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import logging
import sys
from pathlib import Path
from typing import Any

__all__ = ["routines"]

log = logging.getLogger(__name__)

_NAME = "scipy.linalg._flapack"


def _from_scipy_linalg() -> Any:
    from scipy.linalg import lapack

    return lapack


def _compiled_module() -> Any:
    """``scipy.linalg._flapack`` loaded from its file, or ``None``."""
    spec = importlib.util.find_spec("scipy")  # a top-level name: scipy is not imported
    if spec is None or not spec.submodule_search_locations:
        return None
    folders = [str(Path(p) / "linalg") for p in spec.submodule_search_locations]
    ext = importlib.machinery.PathFinder.find_spec(_NAME, folders)
    if ext is None or not isinstance(ext.loader, importlib.machinery.ExtensionFileLoader):
        return None
    try:
        module = importlib.util.module_from_spec(ext)
        ext.loader.exec_module(module)
    finally:
        # loading registers the module in sys.modules, while its package is not imported:
        # a later ``import scipy.linalg`` then found it there and never set the package's
        # ``_flapack`` attribute. Without the entry, that import loads the module again
        # (the interpreter hands out the same compiled functions) and sets it.
        sys.modules.pop(_NAME, None)
    return module


def routines() -> tuple[Any, Any]:
    """``(dposv, dgesdd)``: scipy's f2py wrappers of LAPACK's Cholesky solve and
    divide-and-conquer SVD, with the signatures of :mod:`scipy.linalg.lapack`."""
    module = None
    if "scipy.linalg" not in sys.modules:
        try:
            module = _compiled_module()
        except (ImportError, OSError) as exc:  # another layout: the plain import below
            log.debug("scipy's LAPACK module not loaded from its file (%s)", exc)
            module = None
    if module is None or not (hasattr(module, "dposv") and hasattr(module, "dgesdd")):
        module = _from_scipy_linalg()
    return module.dposv, module.dgesdd
