#!/usr/bin/env bash
# Runs an emitted flapfsi sweep on a real single-node Slurm on this machine (issue 7, item 4):
# installs Debian's slurm-wlm and munge if missing (needs root), writes a one-node slurm.conf,
# starts munged, slurmctld and slurmd, emits a small ROM sweep, submits it with sbatch, waits,
# collects, and compares the table with the same sweep run locally. Usage:
#   scripts/slurm_local.sh [OUT_DIR]        (default /tmp/flapfsi-slurm)
# The daemons are stopped at the end. The report goes to OUT_DIR/report.md.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${1:-/tmp/flapfsi-slurm}"
rm -rf "$OUT"; mkdir -p "$OUT"
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >/dev/null || {
    apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >/dev/null; }
fi
cargo build --release -q
tdir=${CARGO_TARGET_DIR:-target}; [[ $tdir = /* ]] || tdir=$PWD/$tdir
BIN="$tdir/release/flapfsi"
HOST="$(hostname -s)"
CPUS="$(nproc)"
MEM="$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))"
CONF=/etc/slurm/slurm.conf
mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/munge /var/lib/munge /var/log/munge
cat > "$CONF" <<CONF
ClusterName=flapfsi-local
SlurmctldHost=$HOST
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmdSpoolDir=/var/spool/slurmd
StateSaveLocation=/var/spool/slurmctld
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
SlurmUser=root
NodeName=$HOST CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
[ -s /etc/munge/munge.key ] || { mkdir -p /etc/munge; dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 2>/dev/null; }
chown -R root:root /etc/munge /var/lib/munge /var/log/munge /run/munge; chmod 700 /etc/munge; chmod 400 /etc/munge/munge.key
pkill -x slurmd 2>/dev/null || true; pkill -x slurmctld 2>/dev/null || true; pkill -x munged 2>/dev/null || true; sleep 1
munged --force
slurmctld -i
slurmd
stop() { pkill -x slurmd || true; pkill -x slurmctld || true; pkill -x munged || true; }
trap stop EXIT
for _ in $(seq 30); do sinfo -h -o %T 2>/dev/null | grep -qE 'idle|mix' && break; sleep 1; done
sinfo

VARY=(--vary kinematics.frequency=8:12:1 --vary rom.modes=1,2)
"$BIN" sweep cases/paper_10hz.toml "${VARY[@]}" --emit slurm "$OUT/array" --time-limit 00:10:00
JOB=$(sbatch --parsable "$OUT/array/sweep.sbatch")
echo "submitted job array $JOB"
t0=$(date +%s)
while squeue -h -j "$JOB" 2>/dev/null | grep -q .; do sleep 1; [ $(( $(date +%s) - t0 )) -lt 600 ] || { echo "timed out"; exit 1; }; done
sacct -j "$JOB" -n -P -o JobID,State,ExitCode 2>/dev/null | head -20 || true
"$BIN" collect "$OUT/array"
"$BIN" sweep cases/paper_10hz.toml "${VARY[@]}" --out "$OUT/local" >/dev/null
python3 - "$OUT" "$JOB" <<'PY'
import csv, sys, pathlib
out = pathlib.Path(sys.argv[1]); job = sys.argv[2]
remote = list(csv.reader(open(out / "array" / "sweep.csv")))
local = list(csv.reader(open(out / "local" / "sweep.csv")))
wall = local[0].index("wall_time_s")
diff = [(r[0], local[0][k]) for r, l in zip(remote[1:], local[1:]) for k, (a, b) in enumerate(zip(r[1:], l)) if k != wall and a != b]
logs = sorted((out / "array" / "logs").glob("*.out"))
rep = [f"# Slurm sweep on a single-node Slurm (job array {job})", "",
       f"{len(remote) - 1} tasks, {sum(1 for r in remote[1:] if r[-1] == 'ok')} ok; {len(logs)} task logs;",
       f"cells differing from the local sweep (wall time excluded): {len(diff)}", ""]
print("\n".join(rep))
(out / "report.md").write_text("\n".join(rep) + "\n")
sys.exit(1 if diff or any(r[-1] != "ok" for r in remote[1:]) else 0)
PY
