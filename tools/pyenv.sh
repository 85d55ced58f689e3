#!/usr/bin/env bash
# Creates (or reuses) the Python venv the interop tests and tools use, and prints its
# interpreter path on stdout (the only thing printed on stdout).
#   TELEECHO_PYENV   venv directory (default: <repo>/target/pyenv)
#   PYTHON           interpreter that creates the venv (default: python3)
# Idempotent: reinstalls only when tools/python-requirements.txt changed or the venv is broken.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${TELEECHO_PYENV:-$repo/target/pyenv}"
requirements="$repo/tools/python-requirements.txt"
stamp="$venv/.requirements.sha256"
want="$(sha256sum "$requirements" | cut -d' ' -f1)"
python="$venv/bin/python"

if [ -x "$python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] \
    && "$python" -c 'import DracoPy, numpy, zenoh, rosbags' >/dev/null 2>&1; then
    echo "$python"
    exit 0
fi

if [ ! -x "$python" ]; then
    "${PYTHON:-python3}" -m venv "$venv" >&2 || {
        echo "pyenv.sh: '${PYTHON:-python3} -m venv' failed (on Debian: apt-get install python3-venv)" >&2
        exit 1
    }
fi
"$python" -m pip install --quiet --disable-pip-version-check --no-input \
    --only-binary=:all: -r "$requirements" >&2
"$python" -c 'import DracoPy, numpy, zenoh, rosbags' >&2
echo "$want" >"$stamp"
echo "$python"
