#!/usr/bin/env bash
# The paper's domain-selection table (its Table I) at x2, one equal budget of 1,500 steps of 64
# patches (the `fast` recipe as the ablation measured it: the mean squared error, lr 5e-4,
# 15-epoch cosine, seed 1, identity initialisation):
#   photos    runs/abl-fast          train/ (the ablation baseline: the same command)
#   thermal   runs/dom-thermal       thermal-train/, selected on thermal-val/
#   fine-tuned runs/dom-adapt        the photo run's first 1,000 steps (runs/dom-photos1000),
#                                    then 500 steps on thermal-train/ (the same recipe at lr 1e-4,
#                                    a 5-epoch cosine), selected on thermal-val/
# and, outside the equal budget, the longer photo model (runs/x2-long at step 5,000, the
# checkpoint of commit 1554448) fine-tuned the same way (runs/dom-adapt-long), and the same run at
# step 10,700 (commit 757a385) fine-tuned for 1,000 steps at lr 5e-4, a 10-epoch cosine
# (runs/dom-adapt-longest). The fine-tunes keep the clean bicubic degradation of the other rows,
# so that only the data differ.
# then `ten eval` of each best model on thermal/ and test-natural/, bicubic and Gaussian
# protocols. Resumable: a run whose checkpoint exists is continued, a finished one is skipped.
#   scripts/experiments/domain.sh            train what is missing, then print the table
#   scripts/experiments/domain.sh --table    print the table only (the runs' best.safetensors must exist)
# DATA (default ../shared/data). The thermal frames are research-use only: nothing trained on
# them is ever shipped or copied into weights/.
set -euo pipefail
cd "$(dirname "$0")/../.."
data="${DATA:-../shared/data}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
ten="${TEN:-target/release/ten}"   # TEN: a fixed binary, so that rebuilding does not change a run midway

train() { # out, then the train flags
  local out=$1
  shift
  local resume=()
  [ -f "$out/last.safetensors" ] && resume=(--resume)
  "$ten" train --scale 2 --seed 1 --tune off --quiet --out "$out" "$@" "${resume[@]}"
}

table() {
  printf '| trained on | steps | thermal, bicubic | thermal, Gaussian | test-natural, bicubic | test-natural, Gaussian |\n|---|---|---|---|---|---|\n'
  for row in "photos:runs/abl-fast:1500" "thermal:runs/dom-thermal:1500" "photos, then thermal:runs/dom-adapt:1000 + 500" \
    "photos, longer:target/x2-long-5000:5000" "photos, longer, then thermal:runs/dom-adapt-long:5000 + 500" \
    "photos, longest:target/x2-long-10700:10700" "photos, longest, then thermal:runs/dom-adapt-longest:10700 + 1000"; do
    IFS=: read -r name dir steps <<<"$row"
    [ -f "$dir/best.safetensors" ] || { echo "domain: $dir/best.safetensors missing" >&2; continue; }
    cells=()
    for set in thermal test-natural; do
      for deg in bicubic gaussian; do
        g=$("$ten" eval --data "$data/$set" --scale 2 --degrade "$deg" --weights "$dir/best.safetensors" --tune off --json 2>/dev/null |
          awk '/"mean": \{/ { m = 1 } m && /"psnr_gain"/ { gsub(/[^-0-9.e]/, "", $2); print $2; exit }')
        cells+=("$(printf '%+.2f' "${g:-nan}")")
      done
    done
    printf '| %s | %s | %s |\n' "$name" "$steps" "$(IFS='|'; echo "${cells[*]}" | sed 's/|/ | /g')"
  done
}

if [ "${1:-}" = "--table" ]; then
  table
  exit 0
fi
[ -x "$ten" ] || cargo build --release --quiet
x2_long() { # commit step: runs/x2-long's checkpoint at that commit, as target/x2-long-<step>/best.safetensors
  mkdir -p "target/x2-long-$2"
  git show "$1:runs/x2-long/last.safetensors" >"target/x2-long-$2/best.safetensors"
}
fast=(--preset fast --loss mean --lr 5e-4 --epochs 15)
thermal=(--data "$data/thermal-train" --val "$data/thermal-val")
train runs/dom-thermal "${fast[@]}" "${thermal[@]}"
train runs/abl-fast "${fast[@]}" --data "$data/train" --val "$data/val"
train runs/dom-photos1000 "${fast[@]}" --data "$data/train" --val "$data/val" --max-steps 1000
tune=(--preset fast --loss mean --epochs 5 --lr 1e-4 "${thermal[@]}")
train runs/dom-adapt "${tune[@]}" --init runs/dom-photos1000/last.safetensors
x2_long 1554448 5000
train runs/dom-adapt-long "${tune[@]}" --init target/x2-long-5000/best.safetensors
x2_long 757a385 10700
train runs/dom-adapt-longest --preset fast --loss mean --epochs 10 --lr 5e-4 "${thermal[@]}" \
  --init target/x2-long-10700/best.safetensors
table
