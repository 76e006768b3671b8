"""Which of ProxSuite's compiled builds the QP controllers use: the plain (SSE2) one, for bit-reproducible runs.

ProxSuite's Python package ships three builds of the same solver
(``proxsuite_pywrap``, ``proxsuite_pywrap_avx2``, ``proxsuite_pywrap_avx512``)
and at import loads the widest one the processor has. In the AVX builds the
answer to the same problem, with the same warm start, differs in the last bits
from one call to the next (about 1e-10 in the torques of ``wbc-qp``). The
answer changes when other allocations move the heap between calls, and not
when the inputs are copied to differently aligned buffers (ProxSuite copies
them): the likely cause is that Eigen's vectorised reductions start with a
scalar part whose length depends on the alignment of the solver's own work
arrays, which the allocator aligns to 16 bytes, not to the 32/64-byte AVX
packets. Runs then differ by about 1e-12 in ``q`` after 1 s, between two
identical runs in one process and between processes. The plain build uses
16-byte packets, which every allocation is aligned to, and gives the same bits
for the same problem whatever the memory layout.

:func:`load` makes ProxSuite load its plain build by answering "no" to its
processor check during its import, and nothing else: the real check module is
imported as usual afterwards. ``import uneven`` calls :func:`install`, which
imports nothing: it puts a finder on ``sys.meta_path`` that answers the same
"no" to whoever imports ProxSuite first in this process (qpsolvers at the
first QP solve, or the caller), so the plain build loads whatever the order. If ProxSuite was imported before ``uneven``
(by the caller), its build cannot change in this process: :data:`BUILD` says
which one runs and a notice on stderr says that QP answers may then differ in
the last bits.
"""

from __future__ import annotations

import sys
import types

#: ProxSuite's module that gives the same bits for the same problem
PLAIN = "proxsuite.proxsuite_pywrap"
#: the ProxSuite build in use in this process (a module name), set by :func:`load`; read it as ``BUILD``
_BUILD: str | None = None


def _no(*_: object) -> bool:
    return False


class _PlainCheckFinder:
    """A ``sys.meta_path`` finder that answers ProxSuite's processor check with "no", once, then steps aside."""

    def find_spec(self, name: str, path: object = None, target: object = None) -> object:
        """The spec of the answering check module for ``proxsuite.instructionset``; None for any other module."""
        if name != "proxsuite.instructionset":
            return None
        _uninstall()
        import importlib.util

        return importlib.util.spec_from_loader(name, _PlainCheck())


class _PlainCheck:
    """The loader of the check module that says "no": ProxSuite then loads its plain build."""

    def create_module(self, spec: object) -> None:
        """A plain module (the import system's default)."""
        return None

    def exec_module(self, module: types.ModuleType) -> None:
        """``has_AVX512F`` and ``has_AVX2`` answer False; the last one asked hands the name back to the real module."""

        def has_avx2() -> bool:
            # ProxSuite asks this last before it loads its plain build: from now on the real check
            # module loads for whoever asks for it
            global _BY_FINDER
            _BY_FINDER = True
            sys.modules.pop(module.__name__, None)
            parent = sys.modules.get("proxsuite")
            if parent is not None and parent.__dict__.get("instructionset") is module:
                del parent.__dict__["instructionset"]
            return False

        module.has_AVX512F = _no  # type: ignore[attr-defined]
        module.has_AVX2 = has_avx2  # type: ignore[attr-defined]


_FINDER = _PlainCheckFinder()
#: ProxSuite was imported (by anyone) through the finder, so with its plain build
_BY_FINDER = False


def install() -> None:
    """Make the first import of ProxSuite in this process load its plain build; if it is already imported, say so.

    Imports nothing (``import uneven`` calls it).
    """
    if _BUILD is not None or _FINDER in sys.meta_path:
        return
    if "proxsuite" in sys.modules:
        load()  # too late to choose: records the build and prints the notice
        return
    sys.meta_path.insert(0, _FINDER)


def _uninstall() -> None:
    if _FINDER in sys.meta_path:
        sys.meta_path.remove(_FINDER)


def load() -> str:
    """Import ProxSuite with its plain build (if not already imported); return the build's module name."""
    global _BUILD
    if _BUILD is not None:
        return _BUILD
    _uninstall()
    preloaded = "proxsuite" in sys.modules and not _BY_FINDER
    if not preloaded:
        check = types.ModuleType("proxsuite.instructionset")
        check.has_AVX512F = check.has_AVX2 = _no  # type: ignore[attr-defined]
        sys.modules[check.__name__] = check
        try:
            import proxsuite
        finally:
            del sys.modules[check.__name__]  # the real check module loads if someone asks for it
    import proxsuite

    _BUILD = getattr(proxsuite, "_submodule", proxsuite).__name__
    if _BUILD != PLAIN:
        why = (
            "ProxSuite was imported before uneven (import uneven first for bit-reproducible runs)"
            if preloaded
            else f"this ProxSuite ({getattr(proxsuite, '__version__', '?')}) did not load its plain build"
        )
        print(
            f"uneven: {why}; it runs {_BUILD}: QP controllers' answers may differ in the last bits "
            "between identical runs",
            file=sys.stderr,
        )
    return _BUILD


def __getattr__(name: str) -> str | None:
    """``BUILD``: the ProxSuite build in use (None while ProxSuite is not imported in this process)."""
    if name != "BUILD":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    if _BUILD is None and "proxsuite" in sys.modules:
        return load()  # imported by someone (through the finder, or before uneven): which build it runs
    return _BUILD
