#!/usr/bin/env bash
# Writes DIR/popN.toml (N ANSUR II occupants, half women, Latin hypercube, seed 1, F05–M95) and
# DIR/sweepN.toml (sweeps/population.toml on that population, no time histories): the population
# sweeps of scripts/memory_bench.sh and scripts/gpu_sweep_bench.sh. Usage: population_sweep.sh N DIR
set -euo pipefail
n=$1
dir=$2
cd "$(dirname "$0")/.."
cat > "$dir/pop$n.toml" <<POP
schema_version = 1
name = "population_$n"
[sample]
source = "ansur2"
count = $n
female_fraction = 0.5
design = "latin_hypercube"
seed = 1
truncate = ["F05", "M95"]
POP
sed -e "s|file = \"../populations/ansur_mixed.toml\"|file = \"pop$n.toml\"|" \
    -e 's|timeseries = true|timeseries = false|' sweeps/population.toml > "$dir/sweep$n.toml"
