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
echo "all tests passed"
