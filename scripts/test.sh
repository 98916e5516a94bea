#!/usr/bin/env bash
# Set everything up (see scripts/setup.sh) and run the whole test suite: mypy --strict on the typed
# packages, then pytest under Xvfb. Extra arguments go to pytest. Exits non-zero on any failure and
# when no test was collected (pytest's exit 5).
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
echo "mirrorstim: mypy --strict protocol presenter/core" >&2
.venv/bin/python -m mypy --strict protocol presenter/core
exec xvfb-run -a -s "-screen 0 1920x1080x24 -noreset" .venv/bin/python -m pytest "$@"
