"""Subcommands of the `authoring` CLI, one module each (see authoring.cli)."""
