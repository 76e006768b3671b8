"""``python -m uneven.cli``: the ``uneven`` command."""

from uneven.cli.main import main

raise SystemExit(main())
