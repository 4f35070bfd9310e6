"""``python -m workbench``: see :mod:`workbench.cli.commands`."""

from workbench.cli.commands import main

raise SystemExit(main())
