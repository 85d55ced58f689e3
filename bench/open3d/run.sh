#!/usr/bin/env bash
# The fit benchmark against Open3D, one run on the same data: builds and runs the fit bench
# (tests/benches/fit.rs) with --dump into a temporary directory, runs the Open3D
# point-to-plane reference (icp_reference.py) on the same frames, and prints both sides
# and the ratio Open3D / ours of the medians. Manual; not part of CI.
#
#   bench/open3d/run.sh [--frames N] [-- ICP_REFERENCE_ARGS...]
#   FRAMES         tracked frames (default 300, 10 s of stream); also --frames N
#   O3D_VENV       the venv for Open3D (default: $CARGO_TARGET_DIR or <repo>/target, /o3d-venv)
#   KEEP_DUMP=1    keep the dumped frames (the directory is printed)
#   CARGO_TARGET_DIR as usual.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
frames="${FRAMES:-300}"
while [ $# -gt 0 ]; do
    case "$1" in
        --frames) frames="$2"; shift 2 ;;
        --) shift; break ;;
        *) break ;;
    esac
done
target="${CARGO_TARGET_DIR:-$repo/target}"
venv="${O3D_VENV:-$target/o3d-venv}"
requirements="$repo/bench/open3d/requirements.txt"

# Open3D's wheel loads libusb at import.
if ! ldconfig -p | grep -q 'libusb-1.0.so.0'; then
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends libusb-1.0-0
fi
python="$venv/bin/python"
stamp="$venv/.requirements.sha256"
want="$(sha256sum "$requirements" | cut -d' ' -f1)"
if ! { [ -x "$python" ] && [ "$(cat "$stamp" 2>/dev/null)" = "$want" ] \
    && "$python" -c 'import open3d' >/dev/null 2>&1; }; then
    [ -x "$python" ] || "${PYTHON:-python3}" -m venv "$venv"
    "$python" -m pip install --quiet --disable-pip-version-check --no-input \
        --only-binary=:all: -r "$requirements"
    "$python" -c 'import open3d'
    echo "$want" >"$stamp"
fi

dump="$(mktemp -d "${TMPDIR:-/tmp}/teleecho-fit-dump.XXXXXX")"
if [ "${KEEP_DUMP:-0}" = 1 ]; then
    echo "== dump kept in $dump"
else
    trap 'rm -rf "$dump"' EXIT
fi

cd "$repo"
echo "== ours: cargo bench -p teleecho-tests --bench fit -- --frames $frames --dump $dump"
cargo bench -p teleecho-tests --bench fit --locked -- --frames "$frames" --dump "$dump" \
    >"$dump/bench.log"
grep -E '^(model|track|dump)' "$dump/bench.log"
echo "== Open3D: bench/open3d/icp_reference.py (same frames)"
"$python" "$repo/bench/open3d/icp_reference.py" "$dump" --json-out "$dump/open3d.json" "$@"
echo "== machine: $(nproc) CPUs, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load average $(cut -d' ' -f1-3 /proc/loadavg)"
