#!/usr/bin/env bash
# tools/slurm-array.sh on a real, single-node Slurm started here (issue 23).
#
# Installs slurm-wlm and munge with apt-get if they are missing, writes a
# one-node slurm.conf under a temporary folder (this host as controller and
# only node, 2 CPUs, no cgroups, no accounting; ../shared/spec/SLURM.md has
# the settings that matter), starts munged (unless one already answers),
# slurmctld and slurmd, waits for the node to be idle, then:
#   1. a synthetic study of 6 sessions through tools/slurm-array.sh
#      (an array of 6 `process` tasks, then `stats` after them): OUT must be
#      byte-identical to `spinelab run` on the same study, every task's exit
#      file 0, and nothing written outside OUT and the logs folder;
#   2. the same study with one session's session.toml corrupted: that task
#      exits non-zero (its exit file and log say so), the other five land,
#      and the stats job names the failed task and exits non-zero.
# Every daemon it started is stopped by its pid on exit, success or failure.
# Run by hand (as root) or from .ci/run when CI=true. Uses target/debug.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD

say() { echo "slurm-test: $*" >&2; }
fail() {
    say "FAILED: $*"
    exit 1
}

[[ $(id -u) == 0 ]] || fail "needs root (apt-get, munged, slurmd)"
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >/dev/null
fi

tmp=$(mktemp -d -t spinelab-slurm.XXXXXX)
pids=()
cleanup() {
    local rc=$?
    for pid in "${pids[@]}"; do
        kill "$pid" 2>/dev/null || true
    done
    for pid in "${pids[@]}"; do
        # wait for each to exit (they are our children)
        wait "$pid" 2>/dev/null || true
    done
    if ((rc != 0)); then
        for log in "$tmp"/munged.log "$tmp"/slurmctld.log "$tmp"/slurmd.log; do
            [[ -f $log ]] && { say "last lines of $log:"; tail -5 "$log" >&2; }
        done
    fi
    rm -rf "$tmp"
    exit "$rc"
}
trap cleanup EXIT

# --- munge -------------------------------------------------------------------
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    if [[ ! -s /etc/munge/munge.key ]]; then
        mkdir -p /etc/munge
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
    chown root:root /etc/munge/munge.key
    chmod 400 /etc/munge/munge.key
    mkdir -p /run/munge /var/lib/munge /var/log/munge
    munged --force --foreground >"$tmp/munged.log" 2>&1 &
    pids+=($!)
    for _ in $(seq 50); do
        munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break
        sleep 0.1
    done
    munge -n | unmunge >/dev/null || fail "munged does not answer"
fi

# --- slurm -------------------------------------------------------------------
host=$(hostname -s)
mkdir -p "$tmp/state" "$tmp/spool"
export SLURM_CONF=$tmp/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=spinelab-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
ReturnToService=2
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
NodeName=$host CPUs=2 State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
# in the foreground, so that $! is the daemon; they log to their LogFile too
slurmctld -D -c >/dev/null 2>&1 &
pids+=($!)
slurmd -D >/dev/null 2>&1 &
pids+=($!)
for _ in $(seq 120); do
    [[ $(sinfo -h -N -o %t 2>/dev/null) == idle ]] && break
    sleep 0.5
done
[[ $(sinfo -h -N -o %t 2>/dev/null) == idle ]] || fail "the node is not idle after 60 s: $(sinfo -N 2>&1 | tail -1)"
say "single-node Slurm up on $host"

# --- the study ----------------------------------------------------------------
cargo build --quiet
bin=$repo/target/debug/spinelab
"$bin" synth "$tmp/study" --subjects 6 --reps 2 --loads 8 --marker-rate 100 \
    --phase-s 1.2 --standing-s 0.5 --single-mvc --seed 11 >/dev/null
"$bin" run -q "$tmp/study" --out "$tmp/whole"

# Submit from an empty folder (the jobs' working directory) and wait for the
# stats job's exit file.
submit_and_wait() {
    local study=$1 out=$2 logs=$3
    mkdir -p "$tmp/cwd"
    (cd "$tmp/cwd" && "$repo/tools/slurm-array.sh" --bin "$bin" --logs "$logs" \
        "$study" "$out" --time=00:10:00) >"$tmp/ids" 2>"$tmp/lines"
    cat "$tmp/lines" >&2
    for _ in $(seq 600); do
        [[ -f $logs/stats.exit ]] && ! squeue -h 2>/dev/null | grep -q . && return 0
        sleep 0.5
    done
    squeue >&2 || true
    fail "the jobs did not finish within 300 s"
}
fingerprint() { (cd "$1" && find . -type f -print0 | LC_ALL=C sort -z | xargs -0 sha256sum); }

before=$(fingerprint "$tmp/study")
submit_and_wait "$tmp/study" "$tmp/jobs" "$tmp/logs"
for i in 0 1 2 3 4 5; do
    [[ $(cat "$tmp/logs/task-$i.exit") == 0 ]] || fail "task $i: exit $(cat "$tmp/logs/task-$i.exit"): $(tail -3 "$tmp/logs/task-$i.log")"
done
[[ $(cat "$tmp/logs/stats.exit") == 0 ]] || fail "stats: $(cat "$tmp/logs/stats.log")"
diff -r "$tmp/whole" "$tmp/jobs" >&2 || fail "the array's outputs differ from spinelab run"
[[ $before == "$(fingerprint "$tmp/study")" ]] || fail "a task wrote into the study folder"
[[ -z $(ls -A "$tmp/cwd") ]] || fail "a task wrote into its working directory: $(ls -A "$tmp/cwd")"
grep -q "6 of 6 sessions processed" "$tmp/logs/stats.log" || fail "stats.log: $(cat "$tmp/logs/stats.log")"
say "6 tasks, then stats: byte-identical to spinelab run"
cp "$tmp/lines" "$tmp/submitted"

# --- one corrupt session --------------------------------------------------------
cp -r "$tmp/study" "$tmp/bad"
bad=$(sed -n 4p "$tmp/logs/sessions.txt")
bad=$tmp/bad/$(basename "$bad")
printf 'subject = \n' >"$bad/session.toml"
submit_and_wait "$tmp/bad" "$tmp/bad-out" "$tmp/bad-logs"
for i in 0 1 2 4 5; do
    [[ $(cat "$tmp/bad-logs/task-$i.exit") == 0 ]] || fail "task $i failed beside the corrupt session"
done
rc=$(cat "$tmp/bad-logs/task-3.exit")
[[ $rc != 0 ]] || fail "the corrupt session's task exited 0"
grep -q "session.toml" "$tmp/bad-logs/task-3.log" || fail "task 3's log does not name session.toml: $(cat "$tmp/bad-logs/task-3.log")"
[[ $(find "$tmp/bad-out/sessions" -mindepth 1 -maxdepth 1 -type d | wc -l) == 5 ]] || fail "not five sessions in the output"
grep -q "task 3 failed (exit $rc): $bad" "$tmp/bad-logs/stats.log" || fail "stats.log: $(cat "$tmp/bad-logs/stats.log")"
grep -q "5 of 6 sessions processed" "$tmp/bad-logs/stats.log" || fail "stats.log: $(cat "$tmp/bad-logs/stats.log")"
[[ $(cat "$tmp/bad-logs/stats.exit") == 0 ]] || fail "spinelab stats failed on the five sessions"
sid=$(awk '$1 == "stats" {print $2}' "$tmp/ids")
scontrol show job "$sid" | grep -q "ExitCode=1:0" || fail "the stats job did not exit 1: $(scontrol show job "$sid" | grep -o 'ExitCode=[^ ]*')"
[[ -f $tmp/bad-out/tables/emg_peak.csv ]] || fail "no tables from the five sessions"
say "a corrupt session: its task exit $rc, five sessions landed, the stats job named it"
say "task 3's log, then the stats job's log:"
sed "s|$tmp|\$TMP|g" "$tmp/bad-logs/task-3.log" "$tmp/bad-logs/stats.log" >&2
say "sbatch lines of the first run:"
sed "s|$tmp|\$TMP|g; s|$repo|\$REPO|g" "$tmp/submitted" >&2
say "passed"
