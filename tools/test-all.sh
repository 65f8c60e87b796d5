#!/usr/bin/env bash
# Runs every test of tiltsim: formatting, lints, Rust unit/integration/doc tests, and the
# ground-station tests with real clients (installed here into .venv). Used by CI (.ci/run).
#
# One optimised build serves everything: the Rust tests run in the release profile, and the
# binary the Python tests start is the target/release/tiltsim that build produced. The client
# .venv is set up in the background while Rust builds, and reused when its stamp says it holds
# exactly tests/python/requirements.txt for this python3.
set -euo pipefail
cd "$(dirname "$0")/.."

start=$SECONDS
phase() { echo "== $1   [$((SECONDS - start)) s]"; }

requirements=tests/python/requirements.txt
stamp=.venv/tiltsim-requirements.stamp
want_stamp="$(python3 --version 2>&1) $(sha256sum "$requirements" | cut -d' ' -f1)"
setup_venv() {
    if [[ -x .venv/bin/python && -f $stamp && "$(cat "$stamp")" == "$want_stamp" ]]; then
        echo "reusing .venv ($want_stamp)"
        return 0
    fi
    rm -f "$stamp"
    python3 -m venv --clear .venv
    .venv/bin/pip install --quiet --disable-pip-version-check -r "$requirements"
    echo "$want_stamp" > "$stamp"
}
venv_log=$(mktemp)
setup_venv > "$venv_log" 2>&1 &
venv_pid=$!
trap 'kill "$venv_pid" 2>/dev/null || true; rm -f "$venv_log"' EXIT

phase "cargo fmt --check"
cargo fmt --all -- --check
phase "cargo clippy"
cargo clippy --all-targets -- -D warnings
phase "cargo test --release (unit, integration; also builds the tiltsim binary)"
cargo test --release --all-targets
phase "cargo test --release --doc"
cargo test --release --doc

phase "real ground-station clients: MAVSDK 4.x, pymavlink, MAVProxy (pytest in .venv)"
if ! wait "$venv_pid"; then
    cat "$venv_log"
    echo "setting up .venv failed" >&2
    exit 1
fi
cat "$venv_log"
target_dir=$(cargo metadata --no-deps --format-version 1 |
    python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')
export TILTSIM_BIN="$target_dir/release/tiltsim"
[[ -x $TILTSIM_BIN ]] || { echo "no tiltsim binary at $TILTSIM_BIN" >&2; exit 1; }
.venv/bin/python -m pytest -q -p no:cacheprovider tests/python
phase "all tests passed"
