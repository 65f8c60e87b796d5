#!/usr/bin/env bash
# Load figures of the MAVLink link under a flood (datagram rates, sim/wall speed and lag, stream
# rates, command latency, memory): tests/link_flood.rs's ignored `flood_benchmark`, in release.
# Wall-clock figures: they depend on the machine and on what else runs on it, so no test asserts
# them. Usage: tools/bench-link-flood.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release --test link_flood -- --ignored --exact flood_benchmark --nocapture
