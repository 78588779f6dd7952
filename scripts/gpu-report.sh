#!/usr/bin/env bash
# One Markdown report of what ten does on this machine's adapters: the adapter list, the tuning
# table, the forward pass at 1280x1024, a training step and the batch pipeline. Run it where a GPU
# is, and add its figures to docs/performance.md.
#   scripts/gpu-report.sh [OUT.md] [--adapter NAME|INDEX]
# SIZE (default 1280x1024), RUNS (5) and FRAMES (64) shrink it for a quick check on a software
# adapter: SIZE=64x64 RUNS=1 FRAMES=4 scripts/gpu-report.sh /tmp/r.md
# It builds ten in release mode first (cargo). Exit non-zero if any step fails; the report so far
# is kept.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-gpu-report-$(date -u +%Y%m%d-%H%M%S).md}"
shift || true
adapter=()
if [ "${1:-}" = "--adapter" ] && [ -n "${2:-}" ]; then
  adapter=(--adapter "$2")
fi
size="${SIZE:-1280x1024}"
runs="${RUNS:-5}"
frames="${FRAMES:-64}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
cargo build --release --quiet
ten=target/release/ten
commit="$(git describe --always --dirty 2>/dev/null || echo unknown)"
section() {
  local title="$1"
  shift
  {
    printf '\n## %s\n\n`%s`\n\n```\n' "$title" "$*"
    "$@" 2>&1
    printf '```\n'
  } >>"$out"
}
{
  printf '# ten GPU report\n\n'
  printf -- '- date: %s\n- commit: %s\n- host: %s, %s cores\n' "$(date -u +%Y-%m-%dT%H:%MZ)" "$commit" \
    "$(grep -m1 'model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ //' || uname -m)" "$(nproc 2>/dev/null || echo '?')"
} >"$out"
section "Adapters" "$ten" devices
section "Tuning (640x512 and the training step)" "$ten" tune --size 640x512 --train "${adapter[@]}"
section "Forward pass, $size" "$ten" bench --size "$size" --runs "$runs" "${adapter[@]}"
# The whole forward and a training step by each convolution algorithm: the table that sets
# `--conv auto`'s default on this GPU (the per-layer rows above time direct and Winograd alike).
for conv in direct winograd; do
  section "Forward pass, $size, --conv $conv" "$ten" bench --size "$size" --runs "$runs" --layer c4 --conv "$conv" "${adapter[@]}"
  section "Training step, batch 64, --conv $conv" "$ten" bench --train --batch 64 --runs "$runs" --conv "$conv" "${adapter[@]}"
done
section "Training step, batch 64" "$ten" bench --train --batch 64 --runs "$runs" "${adapter[@]}"
section "Batch pipeline, $frames frames 320x256 -> 640x512" "$ten" bench --frames "$frames" "${adapter[@]}"
echo "wrote $out"
