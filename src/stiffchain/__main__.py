"""``python -m stiffchain``: the command line."""

from .cli import main

raise SystemExit(main())
