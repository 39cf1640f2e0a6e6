#!/usr/bin/env bash
# A cohort as one Slurm job per session: an array of `spinelab process` tasks
# writing into one shared output folder, then one `spinelab stats` job.
#
#   tools/slurm-array.sh [--bin PATH] [--logs DIR] [--dry-run] STUDY OUT [SBATCH-OPTION...]
#
# - Sessions: the sub-folders of STUDY that hold a session.toml, in byte order
#   of their names. Array task i processes line i+1 of LOGS/sessions.txt, so
#   the index -> session mapping is fixed when the job is submitted and is
#   on disk to read.
# - Each task runs `spinelab process -q --out OUT SESSION` and writes nothing
#   but OUT/sessions/<subject>/ (replaced as a whole); the scheduler writes the
#   task's log to LOGS/task-<i>.log, and the task its exit status to
#   LOGS/task-<i>.exit. LOGS is outside OUT (default OUT.slurm beside it):
#   OUT holds spinelab outputs only.
# - The stats job depends on the array with afterany, not afterok: with
#   afterok one failed task would leave it pending for ever, and nothing
#   would say which session failed. It lists every task whose exit file is
#   missing or non-zero, runs `spinelab stats OUT` (which lists the trials
#   that failed inside the sessions that landed), writes LOGS/stats.exit, and
#   exits non-zero if any task or stats failed.
# - The pipeline is the one `run` would use: each session's study.toml (the
#   folder above the session), recorded in its provenance and reused by stats.
# - SBATCH-OPTIONs (e.g. --partition=short --time=00:30:00 --mem=2G) are given
#   to both sbatch calls. The script prints each sbatch line it runs, then the
#   two job ids ("array <id>", "stats <id>"). --dry-run writes LOGS/sessions.txt
#   and prints the lines without submitting.
# - spinelab must be on a file system the compute nodes share (as STUDY, OUT
#   and LOGS); --bin names it (default: `spinelab` on PATH, made absolute).
set -euo pipefail

die() {
    echo "slurm-array.sh: $*" >&2
    exit 2
}

# --- inside the jobs ---------------------------------------------------------

# One array task: process the session on line SLURM_ARRAY_TASK_ID + 1.
task() {
    local logs=$1
    # shellcheck source=/dev/null
    source "$logs/job.env"
    local i=${SLURM_ARRAY_TASK_ID:?not inside an array task}
    local session
    session=$(sed -n "$((i + 1))p" "$logs/sessions.txt")
    [[ -n $session ]] || die "task $i: no line $((i + 1)) in $logs/sessions.txt"
    echo "task $i: $session"
    local rc=0
    "$BIN" process -q --out "$OUT" "$session" || rc=$?
    echo "$rc" >"$logs/task-$i.exit"
    echo "task $i: exit $rc"
    exit "$rc"
}

# The final job: report the tasks that failed, then `spinelab stats`.
final() {
    local logs=$1
    # shellcheck source=/dev/null
    source "$logs/job.env"
    local failed=0 i rc
    for ((i = 0; i < N; i++)); do
        rc=$(cat "$logs/task-$i.exit" 2>/dev/null || echo "none")
        if [[ $rc != 0 ]]; then
            echo "task $i failed (exit $rc): $(sed -n "$((i + 1))p" "$logs/sessions.txt"); log $logs/task-$i.log"
            failed=$((failed + 1))
        fi
    done
    echo "$((N - failed)) of $N sessions processed"
    rc=0
    "$BIN" stats "$OUT" || rc=$?
    echo "$rc" >"$logs/stats.exit"
    if ((failed > 0 || rc != 0)); then
        exit 1
    fi
}

# --- submission ---------------------------------------------------------------

# Print an sbatch line (to stderr) and run it unless `dry` is 1; the job id
# ("jobid;cluster" on federated clusters: the id alone), JOBID when dry.
submit_line() {
    local dry=$1
    shift
    echo "$*" >&2
    if ((dry == 1)); then
        echo JOBID
        return
    fi
    local id
    id=$("$@")
    echo "${id%%;*}"
}

submit() {
    local bin="" logs="" dry=0
    while [[ $# -gt 0 ]]; do
        case $1 in
        --bin) bin=${2:?--bin needs a path}; shift 2 ;;
        --logs) logs=${2:?--logs needs a folder}; shift 2 ;;
        --dry-run) dry=1; shift ;;
        -h | --help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
        *) break ;;
        esac
    done
    [[ $# -ge 2 ]] || die "usage: tools/slurm-array.sh [--bin PATH] [--logs DIR] [--dry-run] STUDY OUT [SBATCH-OPTION...]"
    local study out
    study=$(realpath -e -- "$1") || die "no study folder $1"
    out=$(realpath -m -- "$2")
    shift 2
    [[ -n $logs ]] || logs="$out.slurm"
    logs=$(realpath -m -- "$logs")
    case "$logs/" in "$out/"*) die "--logs $logs is inside OUT $out" ;; esac
    bin=$(command -v -- "${bin:-spinelab}") || die "no spinelab binary (give --bin)"
    bin=$(realpath -e -- "$bin")

    local sessions=()
    while IFS= read -r -d '' toml; do
        sessions+=("$(dirname -- "$toml")")
    done < <(find "$study" -mindepth 2 -maxdepth 2 -name session.toml -print0 | LC_ALL=C sort -z)
    local n=${#sessions[@]}
    ((n > 0)) || die "no session folder (a sub-folder with session.toml) in $study"

    mkdir -p -- "$logs"
    rm -f -- "$logs"/task-*.exit "$logs"/stats.exit
    printf '%s\n' "${sessions[@]}" >"$logs/sessions.txt"
    printf 'BIN=%q\nOUT=%q\nN=%q\n' "$bin" "$out" "$n" >"$logs/job.env"

    local self
    self=$(realpath -e -- "$0")
    local array=(sbatch --parsable --job-name=spinelab-process "--array=0-$((n - 1))"
        "--output=$logs/task-%a.log" "$@" "$self" --task "$logs")
    local id
    id=$(submit_line "$dry" "${array[@]}")
    local stats=(sbatch --parsable --job-name=spinelab-stats "--dependency=afterany:$id"
        "--output=$logs/stats.log" "$@" "$self" --final "$logs")
    local sid
    sid=$(submit_line "$dry" "${stats[@]}")
    echo "array $id"
    echo "stats $sid"
}

case ${1:-} in
--task) task "${2:?}" ;;
--final) final "${2:?}" ;;
*) submit "$@" ;;
esac
