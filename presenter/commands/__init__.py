"""Subcommands of the `presenter` CLI, one module each (see presenter.cli)."""
