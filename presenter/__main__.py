"""`python -m presenter` runs the presenter CLI."""

from presenter.cli import main

raise SystemExit(main())
