"""Layer 10, the ``uneven`` command: one module per subcommand, :mod:`~uneven.cli.main` the entry point.

``uneven.cli:main`` is the console script. Importing the package imports no
numerical library (SciPy, Matplotlib, Pinocchio, MuJoCo): a subcommand imports
what it needs when it runs.
"""

from uneven.cli.common import EXIT_CODES, OUTPUT_RULE, add_output_options, progress_bar
from uneven.cli.main import build_parser, main
from uneven.cli.run import format_summary

__all__ = ["EXIT_CODES", "OUTPUT_RULE", "add_output_options", "build_parser", "format_summary", "main", "progress_bar"]
