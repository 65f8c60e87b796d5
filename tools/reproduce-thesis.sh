#!/usr/bin/env bash
# Re-flies the thesis flights and refreshes the figures and tables embedded in
# docs/thesis-reproduction.md (flight logs stay in out/thesis; they are too big to commit).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --release -- scenario all --out out/thesis
mkdir -p docs/figures
for f in flight1 flight2 flight3; do
  cp "out/thesis/$f/energy.png" "docs/figures/$f-energy.png"
  for s in reference extended-model extended-control; do
    cp "out/thesis/$f/$s/flight.png" "docs/figures/$f-$s.png"
  done
done
cp out/thesis/summary.md out/thesis/summary.json docs/figures/
echo "figures and summaries refreshed in docs/figures"
