"""``uneven.plots``: the public name of :mod:`uneven.reports.plots` (importing this module gives that module).

Part of the facade: ``import uneven.plots`` and ``uneven.plots`` keep working whatever layer the code lives in.
"""

import importlib
import sys

sys.modules[__name__] = importlib.import_module("uneven.reports.plots")
