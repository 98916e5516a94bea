"""`python -m authoring` runs the authoring CLI."""

from authoring.cli import main

raise SystemExit(main())
