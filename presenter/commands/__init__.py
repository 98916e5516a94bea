"""Subcommands of the `presenter` CLI, one module each (see presenter.cli).

Each module's `register(subparsers)` makes its parser with `protocol.util.command_line.add_command`:
a help line for the command list, a description (usually its docstring's paragraphs) and examples.
"""
