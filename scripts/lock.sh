#!/usr/bin/env bash
# Refresh uv.lock after editing pyproject.toml's dependencies, and scripts/uv-bootstrap.txt with it:
#     bash scripts/lock.sh              # keep the locked versions that still fit, resolve the rest
#     bash scripts/lock.sh --upgrade    # every package to its newest release that fits (today's)
# Extra arguments go to `uv lock` (e.g. --upgrade-package numpy). Then run scripts/test.sh and commit
# pyproject.toml, uv.lock and scripts/uv-bootstrap.txt together. A new uv: change its pin in
# pyproject.toml's setup group and [tool.uv] required-version, then run this.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
ensure_venv_and_uv
.venv/bin/uv lock "$@"
.venv/bin/uv export --frozen --quiet --only-group setup --no-emit-project --format requirements-txt \
    --output-file scripts/uv-bootstrap.txt
echo "mirrorstim: uv.lock and scripts/uv-bootstrap.txt refreshed; run bash scripts/test.sh, then commit them" >&2
