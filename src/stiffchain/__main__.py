"""``python -m stiffchain``: the command line."""

from stiffchain.cli import main

raise SystemExit(main())
