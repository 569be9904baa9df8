#!/usr/bin/env bash
# cluster.sh - start/stop a throw-away single-node Slurm cluster for tests.
#
# Usage:
#   eval "$(tests/slurm/cluster.sh start STATE_DIR)"   # prints `export SLURM_CONF=...`
#   tests/slurm/cluster.sh stop STATE_DIR              # safe to call repeatedly
#
# Everything the daemons write (config, state, spool, logs, pid files) lives
# under STATE_DIR.  The only thing touched outside it is the one-time install
# of Debian's slurm-wlm package when slurmctld/slurmd/sbatch are missing.
#
# Must run as root (SlurmUser=root/SlurmdUser=root, apt-get install).
#
# Tunables (environment):
#   SLURM_TEST_CTLD_PORT     slurmctld port            (default 16817)
#   SLURM_TEST_SLURMD_PORT   slurmd port               (default 16818)
#   SLURM_TEST_NODE          node name                 (default: short uname -n)
#   SLURM_TEST_CPUS          CPUs of the node          (default: nproc)
#   SLURM_TEST_MEMORY_MB     the node's RealMemory, MB (default 2048: jobs may ask --mem)
#   SLURM_TEST_TIMEOUT       seconds to wait for idle  (default 60)
#   SLURM_TEST_MIN_JOB_AGE   slurm.conf MinJobAge      (default 300, see below)
#
# stdout carries only the `export` lines meant for `eval`; every diagnostic
# goes to stderr.
set -euo pipefail

# Keep the real stdout on fd 3 for the export lines, send everything else
# (including apt-get chatter) to stderr so `eval "$(...)"` stays clean.
exec 3>&1 1>&2

# slurmctld/slurmd live in /usr/sbin, which is not always on a caller's PATH.
export PATH="/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin:${PATH:-}"

CTLD_PORT="${SLURM_TEST_CTLD_PORT:-16817}"
SLURMD_PORT="${SLURM_TEST_SLURMD_PORT:-16818}"
TIMEOUT="${SLURM_TEST_TIMEOUT:-60}"
MIN_JOB_AGE="${SLURM_TEST_MIN_JOB_AGE:-300}"

log() { printf 'cluster.sh: %s\n' "$*" >&2; }
die() { log "ERROR: $*"; exit 1; }

usage() {
    echo "usage: $0 {start|stop} STATE_DIR" >&2
    exit 2
}

# Absolute, normalised path of STATE_DIR (it may not exist yet).
abs_dir() {
    realpath -m -- "$1"
}

# ---------------------------------------------------------------------------
# Installation (only when something is missing).
# ---------------------------------------------------------------------------
have_slurm() {
    command -v slurmctld >/dev/null 2>&1 &&
        command -v slurmd >/dev/null 2>&1 &&
        command -v sbatch >/dev/null 2>&1 &&
        command -v sinfo >/dev/null 2>&1
}

install_slurm() {
    have_slurm && return 0
    [ "$(id -u)" -eq 0 ] || die "slurm is not installed and we are not root"
    log "installing slurm-wlm (missing slurmctld/slurmd/sbatch)"

    # The packages' postinst scripts call invoke-rc.d to start munge,
    # slurmctld and slurmd system-wide.  Docker-style images ship a
    # /usr/sbin/policy-rc.d that answers 101 ("don't start"); if there is
    # none, put a temporary one in place for the duration of the install so
    # no system daemon is started behind our back, and remove it afterwards.
    local tmp_policy=""
    if [ ! -e /usr/sbin/policy-rc.d ]; then
        tmp_policy=/usr/sbin/policy-rc.d
        printf '#!/bin/sh\nexit 101\n' >"$tmp_policy"
        chmod 755 "$tmp_policy"
        # shellcheck disable=SC2064
        trap "rm -f '$tmp_policy'" EXIT
    fi

    local apt=(env DEBIAN_FRONTEND=noninteractive apt-get install -y
        --no-install-recommends slurm-wlm)
    if ! "${apt[@]}"; then
        log "install failed; refreshing package lists and retrying"
        apt-get update
        "${apt[@]}"
    fi

    if [ -n "$tmp_policy" ]; then
        rm -f "$tmp_policy"
        trap - EXIT
    fi
    have_slurm || die "slurm-wlm installed but slurmctld/slurmd/sbatch still missing"
}

# ---------------------------------------------------------------------------
# Process helpers.
# ---------------------------------------------------------------------------

# pid_alive PIDFILE NAME: print the pid and succeed if PIDFILE names a live
# process whose command name is NAME (guards against recycled pids).
pid_alive() {
    local pidfile="$1" name="$2" pid comm
    [ -s "$pidfile" ] || return 1
    pid="$(tr -dc '0-9' <"$pidfile")"
    [ -n "$pid" ] || return 1
    comm="$(cat "/proc/$pid/comm" 2>/dev/null)" || return 1
    [ "$comm" = "$name" ] || return 1
    printf '%s\n' "$pid"
}

# Does PID exist and is it not a zombie?
proc_running() {
    local st
    # Field 3 of /proc/PID/stat, after the parenthesised command name.
    st="$(sed -e 's/.*) //' -e 's/ .*//' "/proc/$1/stat" 2>/dev/null)" || return 1
    [ -n "$st" ] && [ "$st" != Z ]
}

# Does process directory /proc/PID (arg 1) have a file inside DIR open?
has_file_in() {
    local fd target
    for fd in "$1"/fd/*; do
        target="$(readlink "$fd" 2>/dev/null)" || continue
        case "$target" in "$2"/*) return 0 ;; esac
    done
    return 1
}

# Pids of every process that belongs to the cluster in DIR, for cleaning up
# stragglers.  A process belongs to it if
#   - its command name starts with "slurm" and it carries our marker
#     variable SLURM_TEST_CLUSTER_DIR=DIR (slurmctld, slurmscriptd, slurmd are
#     started with it), or has its cwd or an open file inside DIR
#     (slurmstepd overwrites its environment with its process title, but it
#     runs in DIR/log with DIR/log/slurmd.log open), or
#   - it descends from such a process (job scripts and their children).
cluster_pids() {
    local dir="$1" p pid comm roots=() out=() ppid
    for p in /proc/[0-9]*; do
        pid="${p#/proc/}"
        comm="$(cat "$p/comm" 2>/dev/null)" || continue
        case "$comm" in slurm*) ;; *) continue ;; esac
        if { tr '\0' '\n' <"$p/environ" | grep -qxF "SLURM_TEST_CLUSTER_DIR=$dir"; } 2>/dev/null ||
            case "$(readlink "$p/cwd" 2>/dev/null)/" in "$dir"/*) true ;; *) false ;; esac ||
            has_file_in "$p" "$dir"; then
            roots+=("$pid")
        fi
    done
    [ "${#roots[@]}" -eq 0 ] && return 0
    # Add descendants: snapshot "pid ppid" once, then grow the set until
    # nothing new turns up.
    local tree=() line rest fields
    for p in /proc/[0-9]*; do
        { read -r line <"$p/stat"; } 2>/dev/null || continue
        rest="${line##*) }"          # fields after "(comm) "
        read -r -a fields <<<"$rest" # fields[0] = state, fields[1] = ppid
        tree+=("${p#/proc/} ${fields[1]}")
    done
    out=("${roots[@]}")
    local changed=1
    while [ "$changed" -eq 1 ]; do
        changed=0
        for line in "${tree[@]}"; do
            pid="${line% *}" ppid="${line#* }"
            case " ${out[*]} " in *" $pid "*) continue ;; esac
            case " ${out[*]} " in *" $ppid "*) out+=("$pid"); changed=1 ;; esac
        done
    done
    printf '%s\n' "${out[@]}"
}

# Is something already listening on 127.0.0.1:PORT?
port_busy() {
    (exec 9<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null
}

dump_logs() {
    local dir="$1" f
    for f in "$dir"/log/*; do
        [ -f "$f" ] || continue
        echo "===== $f =====" >&2
        tail -n 60 "$f" >&2 || true
    done
}

# ---------------------------------------------------------------------------
# start
# ---------------------------------------------------------------------------
write_conf() {
    local dir="$1" node="$2" cpus="$3" host="$4" plugindir memory="${SLURM_TEST_MEMORY_MB:-2048}"
    case "$memory" in
        '' | *[!0-9]*) die "SLURM_TEST_MEMORY_MB must be a number of megabytes" ;;
    esac
    # Debian's multiarch plugin dir (auth_none.so, select_cons_tres.so, ...).
    plugindir="$(dirname "$(dpkg -L slurm-wlm-basic-plugins 2>/dev/null |
        grep -m1 '/auth_none\.so$')" 2>/dev/null || true)"
    [ -n "$plugindir" ] && [ -d "$plugindir" ] ||
        plugindir="/usr/lib/$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || echo x86_64-linux-gnu)/slurm-wlm"

    cat >"$dir/slurm.conf" <<EOF
# Generated by tests/slurm/cluster.sh - throw-away test cluster.
ClusterName=gaitsweeptest
# slurmctld only runs if SlurmctldHost matches \`hostname -s\`; the address in
# parentheses makes clients connect over loopback without any DNS lookup.
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root

# No munge: no authentication, no credential signing.
AuthType=auth/none
CredType=cred/none
# No systemd/cgroup delegation in the sandbox: avoid every cgroup plugin.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
PluginDir=$plugindir
# Don't pick up a system-wide /etc/slurm/plugstack.conf.
PlugStackConfig=$dir/plugstack.conf

# Allocate single CPUs so several array tasks run side by side.
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
# Schedule right away after a submit or a job end instead of batching
# events for batch_sched_delay (default 3 s) - short array tasks start sooner.
SchedulerParameters=batch_sched_delay=0
# A node that was down (e.g. previous run) comes back as soon as it registers.
ReturnToService=2
# Trust the CPU count below instead of draining on hardware mismatch.
SlurmdParameters=config_overrides

# Everything on disk lives under the state directory.
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info

# Short timeouts: this is a test cluster.
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
# How long finished jobs stay visible to squeue/scontrol (Slurm's default,
# 300 s, unless SLURM_TEST_MIN_JOB_AGE says otherwise; Slurm raises values
# below 2 to 2).  It also sets how fast "sbatch --wait" notices the end: it
# polls after 2 s and multiplies the interval by 4 (2, 8, 32 s) while the
# interval is below MinJobAge/2, so MinJobAge<=5 means a poll every 2 s.
MinJobAge=$MIN_JOB_AGE
MessageTimeout=10

NodeName=$node NodeAddr=127.0.0.1 NodeHostname=$node CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
    : >"$dir/plugstack.conf"
}

node_state() {
    timeout 5 sinfo -h -N -n "$1" -o "%T" 2>/dev/null | head -n1
}

cmd_start() {
    local dir="$1" node cpus host pid state deadline start_t p
    [ "$(id -u)" -eq 0 ] || die "must run as root (SlurmUser=root)"
    case "$CTLD_PORT$SLURMD_PORT$TIMEOUT$MIN_JOB_AGE" in
        *[!0-9]*) die "SLURM_TEST_{CTLD_PORT,SLURMD_PORT,TIMEOUT,MIN_JOB_AGE} must be numbers" ;;
    esac
    local port
    for port in "$CTLD_PORT" "$SLURMD_PORT"; do
        if [ "$port" -lt 1 ] || [ "$port" -gt 65535 ] || [ "$CTLD_PORT" -eq "$SLURMD_PORT" ]; then
            die "ports must be distinct and within 1-65535 (got $CTLD_PORT/$SLURMD_PORT)"
        fi
    done
    install_slurm

    # slurmctld refuses to run unless SlurmctldHost equals the short form
    # of gethostname(); uname -n is exactly that, without needing DNS.
    host="$(uname -n)"
    host="${host%%.*}"
    node="${SLURM_TEST_NODE:-$host}"
    cpus="${SLURM_TEST_CPUS:-$(nproc)}"

    if pid="$(pid_alive "$dir/run/slurmctld.pid" slurmctld)" ||
        pid="$(pid_alive "$dir/run/slurmd.pid" slurmd)"; then
        die "a cluster from $dir is already running (pid $pid); run '$0 stop $dir' first"
    fi
    for p in "$CTLD_PORT" "$SLURMD_PORT"; do
        if port_busy "$p"; then
            die "port $p on 127.0.0.1 is in use (set SLURM_TEST_CTLD_PORT/SLURM_TEST_SLURMD_PORT)"
        fi
    done

    # Fresh state every start: no jobs or node state carried over.
    mkdir -p "$dir"
    rm -rf "$dir/state" "$dir/spool" "$dir/run" "$dir/log"
    mkdir -p "$dir/state" "$dir/spool" "$dir/run" "$dir/log"
    write_conf "$dir" "$node" "$cpus" "$host"

    export SLURM_CONF="$dir/slurm.conf"
    # Marker in the daemons' environment; `stop` uses it (and open files
    # under $dir) to find stragglers.
    export SLURM_TEST_CLUSTER_DIR="$dir"

    log "starting slurmctld ($(slurmctld -V)) on 127.0.0.1:$CTLD_PORT"
    # Without -D the daemons fork into the background and write their pid
    # files.  stdio is redirected so they never hold the caller's pipes open
    # (otherwise `$(cluster.sh start ...)` would never return).
    slurmctld -f "$SLURM_CONF" -i </dev/null >>"$dir/log/slurmctld.stdio" 2>&1 ||
        { dump_logs "$dir"; die "slurmctld failed to start"; }
    log "starting slurmd (node $node, $cpus CPUs) on 127.0.0.1:$SLURMD_PORT"
    slurmd -f "$SLURM_CONF" -N "$node" </dev/null >>"$dir/log/slurmd.stdio" 2>&1 ||
        { dump_logs "$dir"; cmd_stop "$dir"; die "slurmd failed to start"; }

    # Wait until the node reports idle.
    start_t=$SECONDS
    deadline=$((SECONDS + TIMEOUT))
    state=""
    while [ "$SECONDS" -lt "$deadline" ]; do
        state="$(node_state "$node" || true)"
        case "$state" in
            idle) break ;;
        esac
        # Give the daemons 5 s to write their pid files, then fail fast if
        # one of them has died instead of waiting for the full timeout.
        if [ "$SECONDS" -ge $((start_t + 5)) ]; then
            pid_alive "$dir/run/slurmctld.pid" slurmctld >/dev/null ||
                { log "slurmctld is not running"; break; }
            pid_alive "$dir/run/slurmd.pid" slurmd >/dev/null ||
                { log "slurmd is not running"; break; }
        fi
        sleep 0.5
    done
    if [ "$state" != "idle" ]; then
        log "node $node did not become idle within ${TIMEOUT}s (state: '${state:-none}')"
        sinfo -N >&2 2>&1 || true
        dump_logs "$dir"
        cmd_stop "$dir" || true
        exit 1
    fi
    log "cluster ready ${SECONDS}s after cluster.sh started: node $node idle"

    # The only thing a caller needs: where the config is.
    printf 'export SLURM_CONF=%q\n' "$SLURM_CONF" >&3
}

# ---------------------------------------------------------------------------
# stop
# ---------------------------------------------------------------------------
cmd_stop() {
    local dir="$1" pids=() pid name
    [ -d "$dir" ] || { log "nothing to stop: $dir does not exist"; return 0; }

    # 1. Cancel leftover jobs while the controller is still up, and give
    #    their slurmstepd processes up to 10 s to clean up (best effort).
    if pid_alive "$dir/run/slurmctld.pid" slurmctld >/dev/null &&
        [ -f "$dir/slurm.conf" ]; then
        export SLURM_CONF="$dir/slurm.conf"
        if [ -n "$(timeout 10 squeue -h -o %i 2>/dev/null || true)" ]; then
            log "cancelling leftover jobs"
            timeout 10 scancel --quiet --full --user="$(id -un)" >/dev/null 2>&1 || true
            for _ in $(seq 50); do
                [ -z "$(timeout 5 squeue -h -o %i 2>/dev/null || true)" ] && break
                sleep 0.2
            done
        fi
    fi

    # 2. Stop the daemons named by our pid files.
    for name in slurmd slurmctld; do
        if pid="$(pid_alive "$dir/run/$name.pid" "$name")"; then
            log "stopping $name (pid $pid)"
            kill -TERM "$pid" 2>/dev/null || true
            pids+=("$pid")
        fi
    done

    # 3. Anything else of ours (slurmstepd, job processes, slurmscriptd).
    for pid in $(cluster_pids "$dir"); do
        case " ${pids[*]:-} " in *" $pid "*) continue ;; esac
        proc_running "$pid" || continue
        log "stopping leftover $(cat "/proc/$pid/comm" 2>/dev/null || echo '?') (pid $pid)"
        kill -TERM "$pid" 2>/dev/null || true
        pids+=("$pid")
    done

    # 4. Wait for them to go; SIGKILL after 20 s, give up 5 s after that.
    #    pid 1 here may reap orphans late, so a zombie counts as gone.
    local waited=0 killed=0 alive
    while :; do
        alive=()
        for pid in "${pids[@]:-}"; do
            if [ -n "$pid" ] && proc_running "$pid"; then alive+=("$pid"); fi
        done
        [ "${#alive[@]}" -eq 0 ] && break
        if [ "$killed" -eq 0 ] && [ "$waited" -ge 100 ]; then
            log "sending SIGKILL to ${alive[*]} after 20s"
            kill -KILL "${alive[@]}" 2>/dev/null || true
            killed=1
        elif [ "$waited" -ge 125 ]; then
            die "processes ${alive[*]} refuse to die"
        fi
        sleep 0.2
        waited=$((waited + 1))
    done
    # 5. Dead daemons are orphans of pid 1, which in this sandbox reaps them
    #    with some delay; wait up to 10 s so `ps` is clean when we return.
    for _ in $(seq 50); do
        alive=()
        for pid in "${pids[@]:-}"; do
            if [ -n "$pid" ] && [ -e "/proc/$pid" ]; then alive+=("$pid"); fi
        done
        [ "${#alive[@]}" -eq 0 ] && break
        sleep 0.2
    done
    rm -f "$dir/run/slurmctld.pid" "$dir/run/slurmd.pid"
    log "stopped"
}

# ---------------------------------------------------------------------------
[ "$#" -eq 2 ] || usage
STATE_DIR="$(abs_dir "$2")"
# slurm.conf values cannot hold blanks, and `start` wipes subdirectories.
case "$STATE_DIR" in
    "" | / | *[[:space:]]*) die "STATE_DIR must be non-empty, not /, and contain no blanks" ;;
esac
case "$1" in
    start) cmd_start "$STATE_DIR" ;;
    stop) cmd_stop "$STATE_DIR" ;;
    *) usage ;;
esac
