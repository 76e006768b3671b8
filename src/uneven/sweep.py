"""``uneven.sweep``: the public name of :mod:`uneven.studies.sweep` (importing this module gives that module).

Part of the facade: ``import uneven.sweep`` and ``uneven.sweep`` keep working whatever layer the code lives in.
"""

import importlib
import sys

sys.modules[__name__] = importlib.import_module("uneven.studies.sweep")
