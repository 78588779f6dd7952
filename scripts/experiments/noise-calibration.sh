#!/usr/bin/env bash
# Calibrates the noise threshold of `--model auto` (runner::NOISY_FROM) at every factor, on the
# validation sets only: val/ (photos) and thermal-val/ (LWIR frames), clean and with seeded noise
# of sigma 1 and 2 levels on the low-resolution input, at x1.5, 2, 2.5, 3, 3.5 and 4. Every image
# is scored with the clean default and with the model for noisy frames (`ten eval --json
# --model clean|noisy`, which also reports the noise measured in each input). For each candidate
# threshold it prints, per factor: the share of clean inputs called noisy, the share of inputs
# with noise of sigma 2 caught, and auto's mean gain on the clean inputs less the clean model's
# (the calibration bars: at most 2 %, all, and no worse than -0.05 dB).
#   scripts/experiments/noise-calibration.sh
# DATA (default ../shared/data); TEN (default target/release/ten).
set -euo pipefail
cd "$(dirname "$0")/../.."
data="${DATA:-../shared/data}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
ten="${TEN:-target/release/ten}"
factors="${FACTORS:-1.5,2,2.5,3,3.5,4}"
tmp="${KEEP:-$(mktemp -d)}"
for set in val thermal-val; do
  for n in 0 1 2; do
    for m in clean noisy; do
      [ -s "$tmp/$set-$n-$m.json" ] && continue
      "$ten" eval --data "$data/$set" --scale "$factors" --noise "$n" --json --quiet --tune off --model "$m" \
        >"$tmp/$set-$n-$m.json" 2>"$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
    done
  done
done
python3 - "$tmp" <<'PY'
import json, sys
tmp = sys.argv[1]
def load(s, n, m):
    doc = json.load(open(f"{tmp}/{s}-{n}-{m}.json"))
    return {str(d["scale"]): d["images"] for d in (doc["factors"] if "factors" in doc else [doc])}
data = {(s, n, m): load(s, n, m) for s in ("val", "thermal-val") for n in (0, 1, 2) for m in ("clean", "noisy")}
factors = list(data[("val", 0, "clean")])
grid = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0)
print("| threshold | " + " | ".join(f"x{f}: clean called noisy / sigma 2 caught / auto - clean on clean (dB)" for f in factors) + " |")
print("|---" * (len(factors) + 1) + "|")
for t in grid:
    cells = []
    for f in factors:
        clean = [(a["input_noise_levels"], a["psnr_gain"], b["psnr_gain"]) for s in ("val", "thermal-val")
                 for a, b in zip(data[(s, 0, "clean")][f], data[(s, 0, "noisy")][f])]
        noisy2 = [a["input_noise_levels"] for s in ("val", "thermal-val") for a in data[(s, 2, "clean")][f]]
        called = sum(m >= t for m, _, _ in clean) / len(clean)
        caught = sum(m >= t for m in noisy2) / len(noisy2)
        loss = sum((q if m >= t else c) - c for m, c, q in clean) / len(clean)
        cells.append(f"{100 * called:.0f} % / {100 * caught:.0f} % / {loss:+.2f}")
    print(f"| {t:g} | " + " | ".join(cells) + " |")
print()
print("measured noise (levels) per factor: clean min..max / sigma 1 min..max / sigma 2 min..max")
for f in factors:
    r = []
    for n in (0, 1, 2):
        v = [a["input_noise_levels"] for s in ("val", "thermal-val") for a in data[(s, n, "clean")][f]]
        r.append(f"{min(v):.2f}..{max(v):.2f}")
    print(f"x{f}: " + " / ".join(r))
PY
