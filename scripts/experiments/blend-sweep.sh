#!/usr/bin/env bash
# Chooses where between two models of one scale a blend (`ten blend A B -t T`) lies, on the
# validation sets only: for each T, the gain over bicubic on val/ (photos) and thermal-val/
# (LWIR frames), bicubic and Gaussian protocols (`ten eval`, whole images, --model clean). The
# rule: the largest mean of the two val/ protocols among the T whose val/ bicubic-protocol gain
# is at most 0.1 dB below A's (the quality issue's bound on trading one protocol for the other).
#   scripts/experiments/blend-sweep.sh A B [SCALE [T ...]]   (default scale 2, T = 0 0.1 0.2 0.3 0.4 0.5 1)
# DATA (default ../shared/data); TEN (default target/release/ten).
set -euo pipefail
cd "$(dirname "$0")/../.."
data="${DATA:-../shared/data}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
ten="${TEN:-target/release/ten}"
[ $# -ge 2 ] || { echo "usage: scripts/experiments/blend-sweep.sh A B [SCALE [T ...]]" >&2; exit 2; }
a="$1" b="$2" s="${3:-2}"
shift $(($# < 3 ? $# : 3))
ts=("$@")
[ "${#ts[@]}" -gt 0 ] || ts=(0 0.1 0.2 0.3 0.4 0.5 1)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
gain() { # weights set degrade -> mean gain dB (the last psnr_gain of the report is the mean's)
  "$ten" eval --data "$data/$2" --scale "$s" --degrade "$3" --weights "$1" --model clean --json --quiet --tune off \
    >"$tmp/eval.json" 2>"$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
  sed -n 's/.*"psnr_gain": *\([-0-9.e]*\).*/\1/p' "$tmp/eval.json" | tail -1
}
printf '| t | val bicubic | val Gaussian | val mean | thermal-val bicubic | thermal-val Gaussian |\n|---|---|---|---|---|---|\n'
rows=()
for t in "${ts[@]}"; do
  "$ten" blend "$a" "$b" -t "$t" -o "$tmp/m.safetensors" --overwrite
  vb=$(gain "$tmp/m.safetensors" val bicubic)
  vg=$(gain "$tmp/m.safetensors" val gaussian)
  tb=$(gain "$tmp/m.safetensors" thermal-val bicubic)
  tg=$(gain "$tmp/m.safetensors" thermal-val gaussian)
  mean=$(awk -v x="$vb" -v y="$vg" 'BEGIN { printf "%.3f", (x + y) / 2 }')
  printf '| %s | %+.3f | %+.3f | %+.3f | %+.3f | %+.3f |\n' "$t" "$vb" "$vg" "$mean" "$tb" "$tg"
  rows+=("$t $vb $mean")
done
# A's val bicubic gain is the row of t = 0 when swept, else measured.
base=$(printf '%s\n' "${rows[@]}" | awk '$1 == 0 { print $2 }')
[ -n "$base" ] || base=$(gain "$a" val bicubic)
pick=$(printf '%s\n' "${rows[@]}" | awk -v b="$base" '$2 >= b - 0.1 && $3 > best { best = $3; t = $1 } END { print t }')
echo "pick: t = $pick (the best val mean with val bicubic within 0.1 dB of A's $base)"
