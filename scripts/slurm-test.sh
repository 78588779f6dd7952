#!/usr/bin/env bash
# A real scheduler test (docs/cluster.md): installs Slurm and munge where missing (Debian's
# slurm-wlm and munge), starts munged, slurmctld and slurmd on this node with a one-node
# configuration in a temporary directory, submits a 4-task job array (`--array=1-7:2`, so the
# indices come from IDs that neither start at 0 nor step by 1) that enhances a folder of frames
# with `ten enhance --shard auto --manifest`, waits for it, and checks:
#   - every task exited 0 and left its JSON log, which reports its share;
#   - the four manifests together list every input exactly once;
#   - every output is byte-identical to a single-process run over the whole folder.
# It stops the daemons it started (by pid) and removes everything it created, on success or not.
#
#   bash scripts/slurm-test.sh        # TEN=path/to/ten (default target/release/ten)
set -euo pipefail
cd "$(dirname "$0")/.."
ten="$(realpath "${TEN:-target/release/ten}")"
[[ -x "$ten" ]] || { echo "slurm-test: $ten is not built (cargo build --release)" >&2; exit 1; }
SUDO=""
[[ "$(id -u)" = 0 ]] || SUDO="sudo"

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null || ! command -v python3 >/dev/null; then
  echo "slurm-test: installing slurm-wlm, munge and python3"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends slurm-wlm munge python3 >/dev/null
fi

work="$(mktemp -d /tmp/ten-slurm.XXXXXX)"
chmod 755 "$work"
pids=()
made_run_munge=""
cleanup() {
  local rc=$?
  for p in "${pids[@]}"; do
    $SUDO kill "$p" 2>/dev/null || true
  done
  for p in "${pids[@]}"; do
    while $SUDO kill -0 "$p" 2>/dev/null; do sleep 0.2; done
  done
  [[ -n "$made_run_munge" ]] && $SUDO rm -rf /run/munge
  $SUDO rm -rf "$work"
  exit $rc
}
trap cleanup EXIT
fail() { echo "slurm-test: FAILED: $*" >&2; for f in "$work"/*.log; do [[ -f "$f" ]] && { echo "--- $f" >&2; tail -n 20 "$f" >&2; }; done; exit 1; }

# munge: the package's key; the daemon as the munge user, as its unit does.
if [[ ! -d /run/munge ]]; then
  $SUDO install -d -o munge -g munge -m 0755 /run/munge
  made_run_munge=1
fi
[[ -f /etc/munge/munge.key ]] || fail "no /etc/munge/munge.key (the munge package makes it)"
$SUDO install -d -o munge -g munge -m 0755 "$work/munge"
$SUDO runuser -u munge -- /usr/sbin/munged --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" \
  --seed-file="$work/munge/munged.seed" --socket=/run/munge/munge.socket.2 --force
for _ in $(seq 50); do [[ -s "$work/munge/munged.pid" ]] && break; sleep 0.1; done
[[ -s "$work/munge/munged.pid" ]] || fail "munged did not start"
pids+=("$(cat "$work/munge/munged.pid")")

host="$(hostname -s)"
mkdir -p "$work/state" "$work/spool" "$work/logs"
cat >"$work/slurm.conf" <<EOF
ClusterName=ten-test
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
NodeName=$host CPUs=$(nproc) RealMemory=1000 State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$work/slurm.conf"
$SUDO env SLURM_CONF="$SLURM_CONF" slurmctld -D -i >"$work/slurmctld.out.log" 2>&1 &
pids+=("$!")
$SUDO env SLURM_CONF="$SLURM_CONF" slurmd -D >"$work/slurmd.out.log" 2>&1 &
pids+=("$!")
for _ in $(seq 100); do
  sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed)' && break
  sleep 0.2
done
sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed)' || fail "the node did not come up ($(sinfo -h 2>&1 | head -1))"

# The frames: 11 small gray images; the reference: one process over the whole folder.
mkdir -p "$work/in"
python3 - "$work/in" <<'EOF'
import struct, sys, zlib
def png(path, w, h, seed):
    rows = b"".join(b"\0" + bytes((x * 7 + y * 13 + seed * 31) % 256 for x in range(w)) for y in range(h))
    chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
    open(path, "wb").write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))
for i in range(11):
    png(f"{sys.argv[1]}/f{i:02}.png", 24 + i, 18, i)
EOF
[[ "$(ls "$work/in" | wc -l)" = 11 ]] || fail "could not write the input frames"
"$ten" enhance "$work/in" -o "$work/ref" --scale 2 --quiet --tune off || fail "the single-process run failed"

cat >"$work/job.sh" <<EOF
#!/bin/bash
#SBATCH --array=1-7:2
#SBATCH --cpus-per-task=1
#SBATCH --output=$work/logs/task-%a.log
"$ten" enhance "$work/in" -o "$work/out" --scale 2 --shard auto --tune off \\
  --manifest "$work/logs/manifest-\${SLURM_ARRAY_TASK_ID}.jsonl" --json >"$work/logs/report-\${SLURM_ARRAY_TASK_ID}.json"
rc=\$?
echo "\$rc" >"$work/logs/rc-\${SLURM_ARRAY_TASK_ID}"
exit \$rc
EOF
chmod +x "$work/job.sh"
echo "slurm-test: $(sbatch --version), node $host: submitting a 4-task array"
sbatch --wait --quiet "$work/job.sh" || fail "sbatch --wait reported a failed task"

for id in 1 3 5 7; do
  [[ "$(cat "$work/logs/rc-$id" 2>/dev/null)" = 0 ]] || fail "task $id exited $(cat "$work/logs/rc-$id" 2>/dev/null || echo '(no exit code)')"
  python3 -c "import json,sys; s=json.load(open(sys.argv[1]))['summary']['shard']; assert s['source']=='slurm' and s['count']==4 and s['index']==(int(sys.argv[2])-1)//2 and s['of']==11, s" \
    "$work/logs/report-$id.json" "$id" || fail "task $id's report does not give its share"
done
listed="$(cat "$work"/logs/manifest-*.jsonl | python3 -c "import json,sys; print('\n'.join(sorted(json.loads(l)['input'] for l in sys.stdin)))")"
expected="$(ls "$work"/in/*.png | sort)"
[[ "$listed" == "$expected" ]] || fail "the manifests do not list every input exactly once: $(diff <(echo "$listed") <(echo "$expected") | head -5)"
for f in "$work"/ref/*.png; do
  cmp -s "$f" "$work/out/$(basename "$f")" || fail "$(basename "$f") differs from the single-process run"
done
[[ "$(ls "$work/out" | wc -l)" = 11 ]] || fail "$(ls "$work/out" | wc -l) outputs, expected 11"
echo "slurm-test: 4 array tasks enhanced 11 frames: each exactly once, byte-identical to one process; every task exited 0"
