#!/usr/bin/env bash
# Chooses how the clean default serves a factor with no model of its own (net::select::
# strategy_for), on the validation sets only: val/ (photos) and thermal-val/ (LWIR frames), clean,
# antialiased bicubic degradation. At each factor it scores (`ten eval --json`, mean PSNR gain
# over bicubic) the multi-scale model run at the factor (`--model multi`, the direct strategy)
# and the clean default (`--model clean`: between x1 and x4 the per-scale model of the whole
# factor above, then the area downscale; past x4 the x4 model, then bicubic the rest of the way),
# and prints one table row per factor. BASE=x4 scores the x4 model run at the factor instead of
# the multi-scale one (past x4, where the multi-scale model's range ends).
#   scripts/experiments/factor-strategies.sh [FACTORS]   (default 1.1,...,3.75 below)
#   BASE=x4 scripts/experiments/factor-strategies.sh 4.5,5,6,8
# DATA (default ../shared/data); TEN (default target/release/ten).
set -euo pipefail
cd "$(dirname "$0")/../.."
data="${DATA:-../shared/data}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
ten="${TEN:-target/release/ten}"
factors="${1:-1.1,1.25,1.5,1.75,2.25,2.5,2.75,3.25,3.5,3.75}"
base="${BASE:-multi}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for set in val thermal-val; do
  for m in "$base" clean; do
    "$ten" eval --data "$data/$set" --scale "$factors" --json --quiet --tune off --model "$m" \
      >"$tmp/$set-$m.json" 2>"$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
  done
done
python3 - "$tmp" "$base" <<'PY'
import json, sys
tmp, base = sys.argv[1], sys.argv[2]
def gains(name):
    doc = json.load(open(f"{tmp}/{name}.json"))
    docs = doc["factors"] if "factors" in doc else [doc]
    return {str(d["scale"]): (d["mean"]["psnr_ten"] - d["mean"]["psnr_bicubic"], d["model_name"], d["strategy"]) for d in docs}
g = {(s, m): gains(f"{s}-{m}") for s in ("val", "thermal-val") for m in (base, "clean")}
print(f"| factor | val/: {base} at f | val/: clean default | thermal-val/: {base} at f | thermal-val/: clean default | default's strategy |")
print("|---|---|---|---|---|---|")
for f in g[("val", base)]:
    row = [f"{g[(s, m)][f][0]:+.2f}" for s in ("val", "thermal-val") for m in (base, "clean")]
    _, name, strat = g[("val", "clean")][f]
    print(f"| {f} | " + " | ".join(row) + f" | {name}, {strat} |")
PY
