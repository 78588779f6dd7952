#!/usr/bin/env bash
# The equal-budget recipe ablation at x2: the `fast` preset from its identity initialisation,
# 15 epochs = 1,500 steps of 64 patches, seed 1, and one change per variant. Each variant trains
# into runs/abl-<name> (resumed when its checkpoint exists, so an interrupted ablation continues
# where it stopped); then the table of best validation gain and training seconds is printed.
#   scripts/ablation.sh [NAME ...]     run these variants (default: all), then print the table
#   scripts/ablation.sh --table        print the table only
# DATA (default ../shared/data) holds train/ and val/; TEN (default target/release/ten) is the
# binary, so that a rebuild does not change it under a running ablation. Commit
# runs/abl-*/last.safetensors and log.jsonl before a machine goes away.
set -euo pipefail
cd "$(dirname "$0")/.."
data="${DATA:-../shared/data}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"

declare -A flags=(
  [fast]=""
  [patch48]="--patch 48"
  [patch64]="--patch 64"
  [margin7]="--loss-margin 7"
  [energy]="--energy-sampling"
  [l1]="--loss l1"
  [lr-half]="--lr 2.5e-4"
  [lr-double]="--lr 1e-3"
)
order=(fast patch48 patch64 margin7 energy l1 lr-half lr-double)

table() {
  printf '| variant | flags | best val gain dB (step) | training seconds |\n|---|---|---|---|\n'
  for n in "${order[@]}"; do
    log="runs/abl-$n/log.jsonl"
    [ -f "$log" ] || continue
    # Best epoch by val_gain_db, and the sum of the per-epoch seconds.
    best=$(sed -n 's/.*"step":\([0-9]*\).*"val_gain_db":\([-0-9.e]*\).*/\2 \1/p' "$log" | sort -g | tail -1)
    secs=$(sed -n 's/.*"seconds":\([0-9.e]*\).*/\1/p' "$log" | awk '{s += $1} END {print s + 0}')
    printf '| %s | `%s` | %.3f (%s) | %.0f |\n' "$n" "${flags[$n]:-}" "${best%% *}" "${best##* }" "${secs:-0}"
  done
}

if [ "${1:-}" = "--table" ]; then
  table
  exit 0
fi
ten="${TEN:-target/release/ten}"
[ -x "$ten" ] || cargo build --release --quiet
names=("$@")
[ "${#names[@]}" -gt 0 ] || names=("${order[@]}")
for n in "${names[@]}"; do
  [ -n "${flags[$n]+set}" ] || { echo "ablation: no variant $n (have: ${order[*]})" >&2; exit 2; }
  out="runs/abl-$n"
  resume=()
  [ -f "$out/last.safetensors" ] && resume=(--resume)
  # shellcheck disable=SC2086 # the flags are words
  "$ten" train --data "$data/train" --val "$data/val" --scale 2 --preset fast --epochs 15 \
    --seed 1 --tune off --quiet --out "$out" ${flags[$n]} "${resume[@]}"
done
table
