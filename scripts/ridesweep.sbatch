#!/usr/bin/env bash
# A sweep as a Slurm job array, one shard per task:
#
#   sbatch --array=1-16 scripts/ridesweep.sbatch sweeps/population.toml out/population 16
#
# Arguments: the sweep file, the output folder (the shards go to OUT/shard-I-of-N/), and N, the number
# of shards (default: the array's task count; give it when rerunning some shards, for example the line
# `ridesweep shards OUT` prints). A task that is requeued (preempted, or after a node failure) resumes
# its finished batches. Threads follow the CPUs Slurm gives the task; for a GPU node, submit with
# `--gres=gpu:1` and set RIDESWEEP_BACKEND=gpu: each task opens the card Slurm bound it to (its
# CUDA_VISIBLE_DEVICES; `ridesweep info` says which), so the shards spread over the node's cards.
# When done: `ridesweep merge OUT` (or point a study at OUT directly).
#SBATCH --job-name=ridesweep
#SBATCH --cpus-per-task=4
#SBATCH --mem-per-cpu=2G
#SBATCH --time=04:00:00
#SBATCH --requeue
#SBATCH --output=ridesweep-%A_%a.out
set -euo pipefail
sweep=${1:?usage: sbatch --array=1-N ridesweep.sbatch SWEEP OUT [N]}
out=${2:?usage: sbatch --array=1-N ridesweep.sbatch SWEEP OUT [N]}
shards=${3:-${SLURM_ARRAY_TASK_COUNT:?not a task of a job array}}
exec ridesweep --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet run "$sweep" --out "$out" \
  --shard "${SLURM_ARRAY_TASK_ID}/${shards}" --backend "${RIDESWEEP_BACKEND:-cpu}" --resume
