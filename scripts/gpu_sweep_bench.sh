#!/usr/bin/env bash
# GPU sweep benchmark (not a test; issue 18): ANSUR II populations of N occupants through 20 s of
# vertical random vibration on a GPU backend, without frames, and where the wall time goes: the
# solver's stepping, the host's tables (and how much of that was not overlapped with the next batch's
# stepping), and the bytes read back per variant (manifest). Usage:
#   scripts/gpu_sweep_bench.sh [--backend gpu|software-gpu] [N ...]   (default: gpu, 16384 131072)
set -euo pipefail
cd "$(dirname "$0")/.."
backend=gpu
if [ "${1:-}" = "--backend" ]; then backend=$2; shift 2; fi
bin="${CARGO_TARGET_DIR:-target}/release/ridesweep"
cargo build --release --quiet
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sizes=("$@")
[ ${#sizes[@]} -eq 0 ] && sizes=(16384 131072)
for n in "${sizes[@]}"; do
  scripts/population_sweep.sh "$n" "$work"
  start=$(date +%s.%N)
  "$bin" run "$work/sweep$n.toml" --out "$work/out$n" --backend "$backend" 2>"$work/log$n" || { cat "$work/log$n"; exit 1; }
  wall=$(python3 -c "print(f'{$(date +%s.%N) - $start:.1f}')")
  grep -E "stepping:|tables:" "$work/log$n" | sed "s/^/  N = $n: /"
  python3 - "$work/out$n/manifest.json" "$n" "$wall" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
n, wall = int(sys.argv[2]), float(sys.argv[3])
v = max(m.get("device_readback_variants", 0), 1)
print(f"  N = {n}: {m['adapter']}, {m['batches']} batches of {m['batch_variants']}, wall {wall} s "
      f"(run {m['wall_s']:.1f} s), {m.get('device_readback_bytes', 0) / v:.0f} bytes read back per variant, "
      f"{m.get('device_frame_variants', 0)} variants with frames, "
      f"{n * 22.0 / m['wall_s']:.0f} occupant-s/s over the whole run")
PY
done
