"""``python -m pushrecovery`` is the CLI."""

from pushrecovery.cli import main

raise SystemExit(main())
