#!/usr/bin/env bash
# Set everything up (see scripts/setup.sh) and run the main job: the end-to-end demo.
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
exec .venv/bin/python scripts/demo.py "$@"
