#!/usr/bin/env bash
# Runs every test of tiltsim: formatting, lints, Rust unit/integration/doc tests, and the
# ground-station tests with real clients (installed here into .venv). Used by CI (.ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy"
cargo clippy --all-targets -- -D warnings
echo "== cargo test (unit, integration)"
cargo test --all-targets
echo "== cargo test --doc"
cargo test --doc
echo "== real ground-station clients: MAVSDK 4.x, pymavlink, MAVProxy (pytest in .venv)"
cargo build --release --bin tiltsim
python3 -m venv .venv
.venv/bin/pip install --quiet --disable-pip-version-check \
    'pymavlink>=2.4.50,<2.5' 'mavsdk>=4.1,<5' 'MAVProxy>=1.8.75,<1.9' 'pytest>=8,<10' 'mcap>=1.6,<2' 'websockets>=13,<16'
.venv/bin/python -m pytest -q -p no:cacheprovider tests/python
echo "all tests passed"
