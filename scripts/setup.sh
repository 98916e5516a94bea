# Shared set-up for scripts/demo.sh and scripts/test.sh; source it, do not run it.
# Installs (as root) or names (otherwise) the Debian packages, creates .venv with the Python of
# .python-version, checks that uv.lock matches pyproject.toml and installs exactly uv.lock (the project
# with its dev extra). Idempotent: a second run with nothing changed only checks and returns.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
ensure_debian_packages
ensure_venv_and_uv
check_lock
sync_lock
