"""Helpers both programs share that are no part of the controller's contract (not exported by `protocol`).

- `protocol.util.atomic_files`: the one atomic, durable file writer (and its stale temporary files).
- `protocol.util.command_line`: the one command-line builder of `presenter` and `authoring`, with the
  option validators both use.
- `protocol.util.toml_text`: TOML text as the repository writes it (short arrays on one line).
"""
