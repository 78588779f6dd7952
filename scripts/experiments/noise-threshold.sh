#!/usr/bin/env bash
# Chooses runner::NOISY_FROM, the measured input noise (8-bit levels) from which `--model auto`
# gives a frame to the model for noisy frames, on the validation sets only: val/ (photos) and
# thermal-val/ (LWIR frames), each clean and with seeded noise of sigma 1 and 2 levels on the
# low-resolution input, at x2. Every image is scored with both models (`ten eval --json`, which
# also reports the noise measured in each input); for each candidate threshold the table gives
# the mean gain over bicubic, per set, when each image goes to the model its measured noise
# picks. The rule is the threshold with the best mean over the six sets; where several tie (to
# 0.005 dB), the middle one of them, the farthest from both sides.
#   scripts/experiments/noise-threshold.sh [NOISY_WEIGHTS]   (default weights/ten_x2_noisy.safetensors)
# DATA (default ../shared/data); TEN (default target/release/ten).
set -euo pipefail
cd "$(dirname "$0")/../.."
data="${DATA:-../shared/data}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
ten="${TEN:-target/release/ten}"
noisy="${1:-weights/ten_x2_noisy.safetensors}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for set in val thermal-val; do
  for n in 0 1 2; do
    # --model clean with --weights: the file alone, so each run scores exactly one model.
    for m in clean noisy; do
      w=()
      [ "$m" = noisy ] && w=(--weights "$noisy")
      "$ten" eval --data "$data/$set" --scale 2 --noise "$n" --json --quiet --tune off --model clean "${w[@]}" \
        >"$tmp/$set-$n-$m.json" 2>"$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
    done
  done
done
python3 - "$tmp" <<'EOF'
import json, sys
tmp = sys.argv[1]
sets = [(s, n) for s in ("val", "thermal-val") for n in (0, 1, 2)]
rows = {}
for s, n in sets:
    c = json.load(open(f"{tmp}/{s}-{n}-clean.json"))["images"]
    q = json.load(open(f"{tmp}/{s}-{n}-noisy.json"))["images"]
    rows[(s, n)] = [(a["input_noise_levels"], a["psnr_gain"], b["psnr_gain"]) for a, b in zip(c, q)]
head = " | ".join(f"{s} noise {n}" for s, n in sets)
print(f"| threshold (levels) | {head} | mean |")
print("|---" * (len(sets) + 2) + "|")
grid = (0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0, float("inf"))
score = {}
for t in grid:
    means = [sum(q if m >= t else c for m, c, q in rows[k]) / len(rows[k]) for k in sets]
    score[t] = sum(means) / len(means)
    name = "never (clean model)" if t == float("inf") else ("always (noisy model)" if t == 0 else f"{t:g}")
    print(f"| {name} | " + " | ".join(f"{g:+.2f}" for g in means) + f" | {score[t]:+.3f} |")
best = max(score.values())
tied = [t for t in grid if score[t] >= best - 0.005]
print(f"\nchosen: {tied[len(tied) // 2]:g} levels (best mean {best:+.3f} dB at {', '.join(f'{t:g}' for t in tied)})")
EOF
