#!/usr/bin/env bash
# The equal-budget recipe ablation at x2: the `fast` preset as it was measured (the mean squared
# error, lr 5e-4) from its identity initialisation, 15 epochs = 1,500 steps of 64 patches,
# seed 1, and one change per variant. Each variant trains into runs/abl-<name> (resumed when its checkpoint
# exists, so an interrupted ablation continues where it stopped); then the table of best
# validation gain and training seconds is printed.
# A variant with a first phase (l1-mse: the L1 loss to step 1,200, then the MSE loss for the
# last 300 steps of the same 1,500) trains its first flags to its switch step, its own after.
# lr-quad (lr x4) looks past lr-double's win; l1-lr-double combines the L1 loss and lr x2.
#   scripts/experiments/ablation.sh [NAME ...]     run these variants (default: all), then print the table
#   scripts/experiments/ablation.sh --table        print the table only
# DATA (default ../shared/data) holds train/ and val/; TEN (default target/release/ten) is the
# binary, so that a rebuild does not change it under a running ablation. Commit
# runs/abl-*/last.safetensors and log.jsonl before a machine goes away.
set -euo pipefail
cd "$(dirname "$0")/../.."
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
  [l1-lr-double]="--loss l1 --lr 1e-3"
  [lr-quad]="--lr 2e-3"
  [l1-mse]="--loss mean"
)
declare -A first=([l1-mse]="--loss l1")
declare -A switch_at=([l1-mse]=1200)
order=(fast patch48 patch64 margin7 energy l1 l1-mse lr-half lr-double lr-quad l1-lr-double)

table() {
  printf '| variant | flags | best val gain dB (step) | training seconds |\n|---|---|---|---|\n'
  for n in "${order[@]}"; do
    log="runs/abl-$n/log.jsonl"
    [ -f "$log" ] || continue
    # Best epoch by val_gain_db, and the sum of the per-epoch seconds.
    best=$(sed -n 's/.*"step":\([0-9]*\).*"val_gain_db":\([-0-9.e]*\).*/\2 \1/p' "$log" | sort -g | tail -1)
    secs=$(sed -n 's/.*"seconds":\([0-9.e]*\).*/\1/p' "$log" | awk '{s += $1} END {print s + 0}')
    fl="\`${flags[$n]:-}\`"
    [ -n "${first[$n]+set}" ] && fl="\`${first[$n]}\` to step ${switch_at[$n]}, then \`${flags[$n]:-}\`"
    [ -n "$best" ] || { printf '| %s | %s | (no validation yet) | |\n' "$n" "$fl"; continue; }
    printf '| %s | %s | %.3f (%s) | %.0f |\n' "$n" "$fl" "${best%% *}" "${best##* }" "${secs:-0}"
  done
}

if [ "${1:-}" = "--table" ]; then
  table
  exit 0
fi
ten="${TEN:-target/release/ten}"
[ -x "$ten" ] || cargo build --release --quiet
names=("$@")
# One training of variant $n's budget into $out with these flags, resumed when it has a checkpoint.
# Every variant keeps the baseline's mean squared error and lr 5e-4 unless it changes them:
# `fast`'s defaults have moved since (to this ablation's winner).
run() {
  local resume=() loss=(--loss mean) lr=(--lr 5e-4)
  [ -f "$out/last.safetensors" ] && resume=(--resume)
  [[ " $* " == *" --loss "* ]] && loss=()
  [[ " $* " == *" --lr "* ]] && lr=()
  "$ten" train --data "$data/train" --val "$data/val" --scale 2 --preset fast --epochs 15 \
    --seed 1 --tune off --quiet --out "$out" "${loss[@]}" "${lr[@]}" "$@" "${resume[@]}"
}
[ "${#names[@]}" -gt 0 ] || names=("${order[@]}")
for n in "${names[@]}"; do
  [ -n "${flags[$n]+set}" ] || { echo "ablation: no variant $n (have: ${order[*]})" >&2; exit 2; }
  out="runs/abl-$n"
  # The first phase stops at its step, and is a no-op once the checkpoint is past it.
  # shellcheck disable=SC2086 # the flags are words
  [ -n "${first[$n]+set}" ] && run ${first[$n]} --max-steps "${switch_at[$n]}"
  # shellcheck disable=SC2086
  run ${flags[$n]}
done
table
