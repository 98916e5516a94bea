"""Helpers both programs share that are no part of the controller's contract (not exported by `protocol`).

- `protocol.util.atomic_files`: the one atomic, durable file writer (and its stale temporary files), and
  the staged names of a several-file write (`authoring.export.staging`), whose dead writers' leftovers it removes.
- `protocol.util.json_files`: the one reader and writer of the programs' JSON files (bounded, atomic).
- `protocol.util.command_line`: the one command-line builder of `presenter` and `authoring`: option
  validators, examples in `--help`, and the output rule (text by default, `--json` for one JSON object).
- `protocol.util.result_text`: a command's result as text: `key: value` lines, aligned tables where it holds them.
- `protocol.util.toml_text`: TOML text as the repository writes it (short arrays on one line).
- `protocol.util.progress`: the one progress line on stderr for long work (both programs' commands).
- `protocol.util.lazy_exports`: front doors (`protocol`, `protocol.stimulus`) that import a name on first use.
"""
