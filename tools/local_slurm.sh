#!/usr/bin/env bash
# A one-node SLURM cluster on this Debian machine, for trying the workflow's cluster path.
#
#   bash tools/local_slurm.sh up [--no-accounting]   # install (once) and start the daemons
#   bash tools/local_slurm.sh status                 # which daemons run, the node's state
#   bash tools/local_slurm.sh down                   # stop exactly the daemons `up` started
#
# Needs root and Debian's packages (slurm-wlm 22.05, munge; with accounting, the default, also
# slurmdbd and MariaDB). `up` runs `apt-get update` and `apt-get install` only when a package
# is missing, writes /etc/slurm/slurm.conf (and slurmdbd.conf), starts munged, mariadbd,
# slurmdbd, slurmctld and slurmd directly (no systemd), records each daemon's PID under
# $LOCAL_SLURM_DIR (default /var/lib/local-slurm), waits until the node is idle and, with
# accounting, creates the account $LOCAL_SLURM_ACCOUNT (default "edwards") for this user.
# `up` again is a no-op when the cluster runs in the asked mode, and restarts it in the other
# mode. `down` stops only the PIDs it recorded (checking each one's command name first).
# Jobs run at niceness $LOCAL_SLURM_NICE (default 5). The node offers all of this machine's
# CPUs and 90% of its memory; MinJobAge is 300 s, which the SLURM executor plugin needs to take
# its job states from squeue (it polls up to 180 s apart).
set -euo pipefail

STATE=${LOCAL_SLURM_DIR:-/var/lib/local-slurm}
ACCOUNT=${LOCAL_SLURM_ACCOUNT:-edwards}
PARTITION=${LOCAL_SLURM_PARTITION:-local}
NICE=${LOCAL_SLURM_NICE:-5}
CLUSTER=localcluster
CONF=/etc/slurm/slurm.conf
DBD_CONF=/etc/slurm/slurmdbd.conf
MARKER="# written by tools/local_slurm.sh"
DB_NAME=slurm_acct_db
DB_USER=slurm
# Order of start; `down` stops in reverse.
DAEMONS=(munged mariadbd slurmdbd slurmctld slurmd)

log() { printf 'local_slurm: %s\n' "$*" >&2; }
die() { log "error: $*"; exit 1; }

usage() {
    sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}

# ---------------------------------------------------------------- PIDs of our daemons

pid_of() {  # the recorded PID of daemon $1 if that process still runs as $1, else nothing
    local f="$STATE/pids/$1.pid" pid
    [[ -s $f ]] || return 0
    pid=$(<"$f")
    if [[ -r /proc/$pid/comm && $(</proc/"$pid"/comm) == "$1" ]]; then
        echo "$pid"
    fi
}

record_pid() {  # record_pid NAME PIDFILE: copy the daemon's own PID file into our state
    local name=$1 file=$2 i
    for ((i = 0; i < 300; i++)); do
        if [[ -s $file ]]; then
            tr -d ' \n' <"$file" >"$STATE/pids/$name.pid"
            [[ -n $(pid_of "$name") ]] && return 0
        fi
        sleep 0.1
    done
    die "$name did not start (no live PID in $file); see $STATE/log/$name.log"
}

foreign_check() {  # refuse to start $1 when an instance we did not start runs already
    local others
    others=$(pgrep -x "$1" || true)
    if [[ -n $others ]]; then
        die "$1 already runs (PID $others) and was not started by this script; stop it first"
    fi
}

wait_for() {  # wait_for SECONDS WHAT COMMAND...: poll COMMAND until it succeeds
    local secs=$1 what=$2 i
    shift 2
    for ((i = 0; i < secs * 5; i++)); do
        if "$@" >/dev/null 2>&1; then return 0; fi
        sleep 0.2
    done
    die "timed out after ${secs}s waiting for $what"
}

stop_daemon() {  # SIGTERM one recorded daemon, wait for it, SIGKILL after 30 s
    local name=$1 pid i
    pid=$(pid_of "$name")
    if [[ -n $pid ]]; then
        log "stopping $name (PID $pid)"
        kill -TERM "$pid" 2>/dev/null || true
        for ((i = 0; i < 150; i++)); do
            [[ -z $(pid_of "$name") ]] && break
            sleep 0.2
        done
        if [[ -n $(pid_of "$name") ]]; then
            log "$name (PID $pid) ignored SIGTERM; sending SIGKILL"
            kill -KILL "$pid" 2>/dev/null || true
        fi
    fi
    rm -f "$STATE/pids/$name.pid"
}

# ---------------------------------------------------------------- installation

install_packages() {  # install_packages ACCOUNTING(yes|no)
    local need=(slurm-wlm slurm-client munge) missing=() p
    [[ $1 == yes ]] && need+=(slurmdbd mariadb-server)
    for p in "${need[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p")
    done
    [[ ${#missing[@]} -eq 0 ]] && return 0
    log "installing ${missing[*]}"
    # Keep the packages' maintainer scripts from starting their services (no systemd here):
    # every daemon is started below, by this script, so that `down` can stop exactly those.
    local policy=/usr/sbin/policy-rc.d made_policy=no
    if [[ ! -e $policy ]]; then
        printf '#!/bin/sh\nexit 101\n' >"$policy" && chmod 755 "$policy" && made_policy=yes
    fi
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        "${missing[@]}" >"$STATE/log/apt.log" 2>&1 || {
        [[ $made_policy == yes ]] && rm -f "$policy"
        die "apt-get install ${missing[*]} failed; see $STATE/log/apt.log"
    }
    [[ $made_policy == yes ]] && rm -f "$policy"
    return 0
}

# ---------------------------------------------------------------- configuration

write_slurm_conf() {  # write_slurm_conf ACCOUNTING(yes|no)
    local host node mem
    host=$(hostname -s)
    # The node as slurmd sees it (sockets, cores, threads), with 90% of its memory offered.
    node=$(slurmd -C | head -n 1 | sed -E 's/ RealMemory=[0-9]+//')
    [[ $node == NodeName=* ]] || die "slurmd -C did not describe this node: $node"
    mem=$(awk '/^MemTotal:/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
    if [[ -e $CONF ]] && ! grep -qF "$MARKER" "$CONF"; then
        die "$CONF exists and was not written by this script; move it away first"
    fi
    {
        echo "$MARKER (one node: $host)"
        echo "ClusterName=$CLUSTER"
        echo "SlurmctldHost=$host"
        echo "SlurmUser=root"
        echo "SlurmdUser=root"
        echo "AuthType=auth/munge"
        echo "StateSaveLocation=$STATE/spool/ctld"
        echo "SlurmdSpoolDir=$STATE/spool/d"
        echo "SlurmctldPidFile=$STATE/run/slurmctld.pid"
        echo "SlurmdPidFile=$STATE/run/slurmd.pid"
        echo "SlurmctldLogFile=$STATE/log/slurmctld.log"
        echo "SlurmdLogFile=$STATE/log/slurmd.log"
        echo "ProctrackType=proctrack/linuxproc"
        echo "TaskPlugin=task/none"
        echo "MpiDefault=none"
        echo "ReturnToService=2"
        echo "SchedulerType=sched/backfill"
        echo "SelectType=select/cons_tres"
        echo "SelectTypeParameters=CR_Core_Memory"
        echo "MinJobAge=300"
        echo "KillWait=10"
        if [[ $1 == yes ]]; then
            echo "AccountingStorageType=accounting_storage/slurmdbd"
            echo "AccountingStorageHost=localhost"
            echo "JobAcctGatherType=jobacct_gather/linux"
        else
            echo "AccountingStorageType=accounting_storage/none"
            echo "JobAcctGatherType=jobacct_gather/none"
        fi
        echo "JobCompType=jobcomp/none"
        echo "$node RealMemory=$mem State=UNKNOWN"
        echo "PartitionName=$PARTITION Nodes=ALL Default=YES MaxTime=INFINITE State=UP"
    } >"$CONF.tmp"
    chmod 644 "$CONF.tmp"
    mv "$CONF.tmp" "$CONF"
}

write_dbd_conf() {  # slurmdbd.conf: mode 600, owned by SlurmUser (root)
    local pass=$1
    if [[ -e $DBD_CONF ]] && ! grep -qF "$MARKER" "$DBD_CONF"; then
        die "$DBD_CONF exists and was not written by this script; move it away first"
    fi
    (
        umask 077
        cat >"$DBD_CONF.tmp" <<EOF
$MARKER
AuthType=auth/munge
DbdHost=localhost
SlurmUser=root
PidFile=$STATE/run/slurmdbd.pid
LogFile=$STATE/log/slurmdbd.log
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageLoc=$DB_NAME
StorageUser=$DB_USER
StoragePass=$pass
EOF
    )
    mv "$DBD_CONF.tmp" "$DBD_CONF"
}

# ---------------------------------------------------------------- daemons

start_munged() {
    [[ -n $(pid_of munged) ]] && return 0
    foreign_check munged
    local key=/etc/munge/munge.key
    if [[ ! -s $key ]]; then
        log "creating $key"
        if command -v mungekey >/dev/null; then
            mungekey --create --keyfile="$key"
        else
            dd if=/dev/urandom of="$key" bs=1024 count=1 status=none
        fi
    fi
    chown munge:munge "$key" && chmod 400 "$key"
    install -d -o munge -g munge -m 755 /run/munge
    rm -f /run/munge/munged.pid
    runuser -u munge -- /usr/sbin/munged >"$STATE/log/munged.log" 2>&1
    record_pid munged /run/munge/munged.pid
    wait_for 20 "munge to answer" bash -c 'munge -n | unmunge'
}

start_mariadbd() {
    [[ -n $(pid_of mariadbd) ]] && return 0
    foreign_check mariadbd
    if [[ ! -d /var/lib/mysql/mysql ]]; then
        log "initialising the MariaDB data directory"
        mariadb-install-db --user=mysql --datadir=/var/lib/mysql \
            >"$STATE/log/mariadb-install.log" 2>&1
    fi
    # mariadbd runs as mysql: its PID file and socket live under /run/mysqld, owned by mysql.
    install -d -o mysql -g mysql -m 755 /run/mysqld
    rm -f /run/mysqld/mysqld.pid
    setsid /usr/sbin/mariadbd --user=mysql --pid-file=/run/mysqld/mysqld.pid \
        --socket=/run/mysqld/mysqld.sock --bind-address=127.0.0.1 \
        </dev/null >"$STATE/log/mariadbd.log" 2>&1 &
    record_pid mariadbd /run/mysqld/mysqld.pid
    wait_for 60 "MariaDB to accept connections" mariadb-admin --socket=/run/mysqld/mysqld.sock ping
}

db_password() {  # one random password for slurmdbd's database user, kept in our state
    local f="$STATE/db_password"
    if [[ ! -s $f ]]; then
        (umask 077 && head -c 18 /dev/urandom | base64 | tr -d '/+=' >"$f")
    fi
    cat "$f"
}

setup_database() {
    local pass=$1
    mariadb --socket=/run/mysqld/mysqld.sock -u root <<EOF
CREATE DATABASE IF NOT EXISTS $DB_NAME;
CREATE USER IF NOT EXISTS '$DB_USER'@'localhost' IDENTIFIED BY '$pass';
ALTER USER '$DB_USER'@'localhost' IDENTIFIED BY '$pass';
GRANT ALL PRIVILEGES ON $DB_NAME.* TO '$DB_USER'@'localhost';
FLUSH PRIVILEGES;
EOF
}

start_slurm_daemon() {  # start_slurm_daemon NAME PIDFILE [NICE]: the daemon forks itself
    local name=$1 pidfile=$2 niceness=${3:-0}
    [[ -n $(pid_of "$name") ]] && return 0
    foreign_check "$name"
    rm -f "$pidfile"
    setsid nice -n "$niceness" "/usr/sbin/$name" </dev/null >>"$STATE/log/$name.out" 2>&1
    record_pid "$name" "$pidfile"
}

node_idle() {
    [[ $(sinfo -h -N -o '%T' 2>/dev/null | head -n 1) == idle* ]]
}

setup_account() {
    local user
    user=$(id -un)
    wait_for 60 "slurmctld to register cluster $CLUSTER with slurmdbd" \
        bash -c "sacctmgr -n -P show cluster format=cluster | grep -qx $CLUSTER"
    if [[ -z $(sacctmgr -n -P show account "$ACCOUNT" format=account) ]]; then
        sacctmgr -i add account "$ACCOUNT" Cluster="$CLUSTER" \
            Description="one-node test cluster" Organization=local >/dev/null
    fi
    if ! sacctmgr -n -P show assoc user="$user" account="$ACCOUNT" format=account | grep -q .; then
        sacctmgr -i add user "$user" Account="$ACCOUNT" Cluster="$CLUSTER" >/dev/null
    fi
}

# ---------------------------------------------------------------- commands

running_mode() {  # accounting | none | "" (nothing of ours runs)
    local d
    for d in "${DAEMONS[@]}"; do
        if [[ -n $(pid_of "$d") ]]; then
            cat "$STATE/mode" 2>/dev/null || echo unknown
            return 0
        fi
    done
}

cmd_up() {
    local accounting=yes mode want
    case ${1:-} in
        "") ;;
        --no-accounting) accounting=no ;;
        *) die "unknown option '$1' (only --no-accounting)" ;;
    esac
    [[ $(id -u) -eq 0 ]] || die "must run as root (it installs packages and starts daemons)"
    want=$([[ $accounting == yes ]] && echo accounting || echo none)
    mode=$(running_mode)
    if [[ -n $mode && $mode != "$want" ]]; then
        log "cluster runs in mode '$mode'; restarting it in mode '$want'"
        cmd_down
    fi
    install -d -m 755 "$STATE" "$STATE/pids" "$STATE/run" "$STATE/log" \
        "$STATE/spool/ctld" "$STATE/spool/d"
    install_packages "$accounting"
    echo "$want" >"$STATE/mode"
    write_slurm_conf "$accounting"
    start_munged
    if [[ $accounting == yes ]]; then
        local pass
        pass=$(db_password)
        start_mariadbd
        setup_database "$pass"
        write_dbd_conf "$pass"
        start_slurm_daemon slurmdbd "$STATE/run/slurmdbd.pid"
        wait_for 60 "slurmdbd to answer" sacctmgr -n show cluster
    fi
    start_slurm_daemon slurmctld "$STATE/run/slurmctld.pid"
    wait_for 60 "slurmctld to answer" scontrol ping
    # Jobs inherit slurmd's niceness: they share this machine's cores with its other work.
    start_slurm_daemon slurmd "$STATE/run/slurmd.pid" "$NICE"
    wait_for 60 "node $(hostname -s) to be idle" node_idle
    [[ $accounting == yes ]] && setup_account
    log "up (mode: $want; partition: $PARTITION; account: $ACCOUNT)"
}

cmd_down() {
    local i
    for ((i = ${#DAEMONS[@]} - 1; i >= 0; i--)); do
        stop_daemon "${DAEMONS[i]}"
    done
    rm -f "$STATE/mode"
    log "down"
}

cmd_status() {
    local d pid rc=0 mode
    mode=$(running_mode)
    echo "mode: ${mode:-down}"
    for d in "${DAEMONS[@]}"; do
        pid=$(pid_of "$d")
        if [[ -n $pid ]]; then
            echo "$d: running (PID $pid)"
        elif [[ $d == mariadbd || $d == slurmdbd ]] && [[ $mode == none ]]; then
            echo "$d: not used"
        else
            echo "$d: stopped"
            [[ -n $mode ]] && rc=3
        fi
    done
    if [[ -n $mode ]]; then
        sinfo -N -o '%N %P %T %c %m' 2>/dev/null || rc=3
    else
        rc=3
    fi
    return "$rc"
}

case ${1:-} in
    up) shift; cmd_up "$@" ;;
    down) cmd_down ;;
    status) cmd_status ;;
    *) usage ;;
esac
