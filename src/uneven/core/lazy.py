"""Heavy libraries imported on first use, so that ``uneven --help`` and ``uneven keys`` start at once.

:func:`lazy_module` is the standard library's recipe (:class:`importlib.util.LazyLoader`):
the module object exists at once and is executed on its first attribute access.
A module already imported is returned as it is.
"""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType


def lazy_module(name: str) -> ModuleType:
    """The module ``name``, executed on first attribute access (as ``import name`` would, later)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None:
        return importlib.import_module(name)  # raises the usual ModuleNotFoundError
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    return module
