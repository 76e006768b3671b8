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

:func:`load` (called by :mod:`uneven.controllers.qp` before it imports
qpsolvers) makes ProxSuite load its plain build by answering "no" to its
processor check during its import, and nothing else: the real check module is
imported as usual afterwards. If ProxSuite was imported before ``uneven``
(by the caller), its build cannot change in this process: :data:`BUILD` says
which one runs and a notice on stderr says that QP answers may then differ in
the last bits.
"""

from __future__ import annotations

import sys
import types

#: ProxSuite's module that gives the same bits for the same problem
PLAIN = "proxsuite.proxsuite_pywrap"
#: the ProxSuite build in use in this process (a module name), set by :func:`load`
BUILD: str | None = None


def _no(*_: object) -> bool:
    return False


def load() -> str:
    """Import ProxSuite with its plain build (if not already imported); return the build's module name."""
    global BUILD
    if BUILD is not None:
        return BUILD
    preloaded = "proxsuite" in sys.modules
    if not preloaded:
        check = types.ModuleType("proxsuite.instructionset")
        check.has_AVX512F = check.has_AVX2 = _no  # type: ignore[attr-defined]
        sys.modules[check.__name__] = check
        try:
            import proxsuite
        finally:
            del sys.modules[check.__name__]  # the real check module loads if someone asks for it
    import proxsuite

    BUILD = getattr(proxsuite, "_submodule", proxsuite).__name__
    if BUILD != PLAIN:
        why = (
            "ProxSuite was imported before uneven (import uneven first for bit-reproducible runs)"
            if preloaded
            else f"this ProxSuite ({getattr(proxsuite, '__version__', '?')}) did not load its plain build"
        )
        print(
            f"uneven: {why}; it runs {BUILD}: QP controllers' answers may differ in the last bits "
            "between identical runs",
            file=sys.stderr,
        )
    return BUILD
