#!/usr/bin/env bash
# Memory benchmark (not a test): peak resident memory of `ridesweep run` for populations of N
# ANSUR II occupants through 20 s of vertical random vibration (f32 lanes, CPU backend), read from
# each run's manifest (VmHWM). Usage: scripts/memory_bench.sh [N ...] (default 100 10000).
# Prints one line per N and the ratio of each to the first.
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${CARGO_TARGET_DIR:-target}/release/ridesweep"
cargo build --release --quiet
work=$(mktemp -d)
sizes=("$@")
[ ${#sizes[@]} -eq 0 ] && sizes=(100 10000)
first=""
for n in "${sizes[@]}"; do
  scripts/population_sweep.sh "$n" "$work"
  start=$(date +%s)
  "$bin" run "$work/sweep$n.toml" --out "$work/out$n" --backend cpu --quiet 2>"$work/log$n" || { cat "$work/log$n"; exit 1; }
  wall=$(( $(date +%s) - start ))
  peak=$(python3 -c "import json,sys; print(json.load(open('$work/out$n/manifest.json'))['peak_resident_memory_bytes'])")
  rows=$(python3 -c "import json; m=json.load(open('$work/out$n/manifest.json')); print(m['status_counts']['ok']+m['status_counts']['unstable'], m['batches'], m['batch_variants'])")
  [ -z "$first" ] && first=$peak
  python3 -c "print(f'N = $n: variants, batches, batch size = $rows; peak RSS {$peak/2**20:.0f} MiB ({$peak/$first:.2f}x the first); wall ${wall} s')"
done
rm -rf "$work"
