#!/bin/bash
# One tecpiv batch spread over a Slurm job array: array task K runs shard K of N of the
# project's pairs (`tecpiv run --shard K/N`), all writing into the project's output directory
# on a shared file system; a job that depends on the whole array then builds the series file
# with the cumulative fields (`tecpiv cumulate`).
#
# Submit (from the directory you want the logs in):
#
#     docs/slurm/tecpiv-array.sh submit PROJECT.toml N [extra sbatch options...]
#
# e.g. `docs/slurm/tecpiv-array.sh submit exp42/tecpiv.toml 16 --partition=gpu --gres=gpu:1`.
# It prints the two job ids. Resubmitting the same command after a crash, a time-out or a
# pre-emption resumes: every task skips the pairs that are already written.
#
# Environment read by the tasks (exported to them by sbatch):
#   TECPIV         the tecpiv binary                  [default: tecpiv on PATH]
#   TECPIV_BACKEND auto | cpu | gpu                   [default: auto]
#
# Exit status of a task: 0 all its pairs written, 1 some pairs failed (bad frames; listed in
# its log), 2 nothing could run (project file, output directory). The cumulate job runs after
# the array whatever the tasks' status (afterany) and reports pairs still missing; a pair lost
# to a bad frame enters the series as missing, not as zero displacement.
#
# Resource defaults below suit a 4000×4000 series on the CPU engine: peak memory of a task is
# a few hundred MB and does not grow with the number of frames (see BENCHMARKS.md).
#
#SBATCH --job-name=tecpiv
#SBATCH --cpus-per-task=8
#SBATCH --mem=4G
#SBATCH --time=04:00:00
#SBATCH --output=tecpiv-%A_%a.log

set -euo pipefail

TECPIV=${TECPIV:-tecpiv}
BACKEND=${TECPIV_BACKEND:-auto}

usage() {
    sed -n '2,12p' "$0" >&2
    exit 2
}

mode=${1:-}
case "$mode" in
submit)
    [ $# -ge 3 ] || usage
    project=$2
    shards=$3
    shift 3
    [[ $shards =~ ^[1-9][0-9]*$ ]] || { echo "N must be a positive integer, not '$shards'" >&2; exit 2; }
    [ -f "$project" ] || { echo "$project: no such project file" >&2; exit 2; }
    script=$(readlink -f "$0")
    array=$(sbatch --parsable --array="1-$shards" "$@" "$script" shard "$project" "$shards")
    array=${array%%;*}
    # The extra options (partition, GPUs) are for the shards; the series needs one core.
    final=$(sbatch --parsable --dependency="afterany:$array" --job-name=tecpiv-cumulate \
        --cpus-per-task=1 --output="tecpiv-cumulate-%j.log" \
        "$script" cumulate "$project")
    echo "array job $array ($shards shards of $project), cumulate job ${final%%;*}"
    ;;
shard)
    [ $# -eq 3 ] || usage
    project=$2
    shards=$3
    k=${SLURM_ARRAY_TASK_ID:?shard mode runs as a Slurm array task (SLURM_ARRAY_TASK_ID unset)}
    threads=${SLURM_CPUS_PER_TASK:-1}
    echo "tecpiv shard $k/$shards of $project on $(hostname), $threads threads, backend $BACKEND"
    # -q: no progress line in the log, failures and the summary still appear.
    exec "$TECPIV" run "$project" --shard "$k/$shards" --threads "$threads" \
        --backend "$BACKEND" -q
    ;;
cumulate)
    [ $# -eq 2 ] || usage
    exec "$TECPIV" cumulate "$2"
    ;;
*)
    usage
    ;;
esac
