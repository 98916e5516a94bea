# The set-up's steps, shared by scripts/setup.sh (all of them) and scripts/lock.sh (uv alone); source it.
# Every step is idempotent and prints what it does on stderr; a failure names its fix in one line.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
PY=${PYTHON:-python3}
WANT_PY=$(cat .python-version)  # the minor version uv.lock is resolved for
# uv never downloads an interpreter of its own, and syncs into this checkout's .venv whatever a caller set.
export UV_PYTHON_DOWNLOADS=never UV_PROJECT_ENVIRONMENT="$ROOT/.venv"
unset VIRTUAL_ENV UV_SYSTEM_PYTHON

die() {
    echo "mirrorstim: $*" >&2
    exit 1
}

# Mesa EGL + llvmpipe for offscreen GL; Xvfb and xauth for the window tests; libzmq's headers and a C
# compiler so that the C controller example is built and run by the tests; GNU Octave and octave-zeromq
# so that the Octave controller example runs in them.
ensure_debian_packages() {
    local deb_packages=(libegl1 libgl1 libgl1-mesa-dri xvfb xauth libzmq3-dev gcc libc6-dev octave octave-zeromq)
    if ! "$PY" -c 'import ensurepip, venv' 2>/dev/null; then deb_packages+=(python3-venv); fi
    local missing=() pkg
    for pkg in "${deb_packages[@]}"; do
        dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q 'install ok installed' || missing+=("$pkg")
    done
    ((${#missing[@]})) || return 0
    if [ "$(id -u)" = 0 ]; then
        echo "mirrorstim: installing Debian packages: ${missing[*]}" >&2
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
    else
        echo "mirrorstim: missing Debian packages: ${missing[*]}" >&2
        die "run as root:  apt-get update && apt-get install -y --no-install-recommends ${missing[*]}"
    fi
}

python_minor() { "$1" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || echo none; }

# .venv with the Python of .python-version, and in it the uv of scripts/uv-bootstrap.txt (hashes checked).
ensure_venv_and_uv() {
    local have
    have=$(python_minor "$PY")
    [ "$have" = "$WANT_PY" ] ||
        die "needs Python $WANT_PY (.python-version; uv.lock is resolved for it), '$PY' is $have: set PYTHON=/path/to/python$WANT_PY"
    if [ -e .venv ] && [ "$(python_minor .venv/bin/python)" != "$WANT_PY" ]; then
        echo "mirrorstim: .venv is not a Python $WANT_PY environment: making it anew" >&2
        rm -rf .venv
    fi
    [ -x .venv/bin/python ] || "$PY" -m venv .venv
    local want_uv
    want_uv=$(sed -n 's/^uv==\([^ ]*\).*/\1/p' scripts/uv-bootstrap.txt)
    if [ "$(.venv/bin/uv --version 2>/dev/null | cut -d' ' -f2)" != "$want_uv" ]; then
        echo "mirrorstim: installing uv $want_uv into .venv (scripts/uv-bootstrap.txt)" >&2
        # uv sync removes the pip that venv seeded; bring it back for this one install.
        .venv/bin/python -m pip --version >/dev/null 2>&1 || .venv/bin/python -m ensurepip -q >/dev/null
        .venv/bin/python -m pip install -q --disable-pip-version-check --no-deps --require-hashes \
            -r scripts/uv-bootstrap.txt
    fi
}

# pyproject.toml and uv.lock agree (offline: a lock that still satisfies pyproject.toml needs no index).
check_lock() {
    if ! .venv/bin/uv lock --check --offline --quiet; then
        die "uv.lock does not match pyproject.toml (uv's reason above): refresh it with 'bash scripts/lock.sh' and commit both"
    fi
}

# Exactly the lock: the setup group first (setuptools, uv), then the project built without isolation
# against that setuptools, with every extra the tests use.
sync_lock() {
    local stamp=.venv/.mirrorstim-installed want
    want=$(cat pyproject.toml uv.lock scripts/uv-bootstrap.txt | sha256sum | cut -d' ' -f1)
    [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] && return 0
    echo "mirrorstim: installing uv.lock into .venv" >&2
    .venv/bin/uv sync --frozen --quiet --extra dev --no-install-project
    .venv/bin/uv sync --frozen --quiet --extra dev
    echo "$want" >"$stamp"
}
