#!/usr/bin/env bash
# Mutation harness of the kernel tests (docs/testing.md): applies each mutant of the catalogue
# (tests/mutants.tsv: shader, text to find, replacement, the bug it stands for) to a copy of
# shaders/, runs `cargo test --release --test kernels` with TEN_SHADER_DIR pointing at the copy
# (the engine then builds its pipelines from there: a mutant costs a test run, not a rebuild),
# and prints the kill rate and every survivor. Exits 1 on a survivor, on a mutant that is not
# valid WGSL or whose text is not found exactly once, or when the unmutated copy fails.
#
#   bash scripts/mutants.sh [CATALOGUE]      # default tests/mutants.tsv
#
# Needs cargo, perl (for literal find-and-replace) and an adapter (lavapipe in CI).
set -euo pipefail
cd "$(dirname "$0")/.."
catalogue=${1:-tests/mutants.tsv}
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
# Kernel tuning never runs in tests; the variable keeps a stray cache out of the timings.
export TEN_TUNE=off

cargo test --release --test kernels --test shaders --no-run --quiet
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

run_tests() { # $1: shader directory; $2: log file. 0 when the kernel tests pass.
  TEN_SHADER_DIR="$1" timeout 300 cargo test --release --quiet --test kernels >"$2" 2>&1
}

# The hook end to end: the unmutated copy must pass, or every mutant would look killed.
cp -r shaders "$work/clean"
if ! run_tests "$work/clean" "$work/clean.log"; then
  echo "mutants: the kernel tests fail on an unmutated copy of shaders/:" >&2
  tail -n 30 "$work/clean.log" >&2
  exit 1
fi

total=0 killed=0 equivalent=0
survivors=() broken=()
start=$(date +%s)
line_no=0
# Fields split on the unit separator, not on tabs: tabs are IFS whitespace in bash and would
# merge an empty replacement with its neighbours.
while IFS=$'\x1f' read -r file find replace bug note; do
  line_no=$((line_no + 1))
  [[ -z "$file" || "$file" == \#* ]] && continue
  id="$catalogue:$line_no $file: $bug"
  total=$((total + 1))
  if [[ ! -f "shaders/$file" ]]; then
    broken+=("$id: no shaders/$file")
    continue
  fi
  count=$(FIND="$find" perl -0ne '$c = () = /\Q$ENV{FIND}\E/g; print $c' "shaders/$file")
  if [[ "$count" != 1 ]]; then
    broken+=("$id: the text to find occurs $count times")
    continue
  fi
  rm -rf "$work/m"
  cp -r shaders "$work/m"
  FIND="$find" REPL="$replace" perl -0pi -e 's/\Q$ENV{FIND}\E/$ENV{REPL}/' "$work/m/$file"
  if cmp -s "shaders/$file" "$work/m/$file"; then
    broken+=("$id: the replacement changes nothing")
    continue
  fi
  if ! TEN_SHADER_DIR="$work/m" cargo test --release --quiet --test shaders shader_directory >"$work/log" 2>&1; then
    broken+=("$id: not valid WGSL ($(grep -m1 -E 'error|panicked' "$work/log" || true))")
    continue
  fi
  if run_tests "$work/m" "$work/log"; then
    if [[ "$note" == equivalent:* ]]; then
      equivalent=$((equivalent + 1))
      echo "equivalent  $id (${note#equivalent: })"
    else
      survivors+=("$id")
      echo "SURVIVED    $id"
    fi
  else
    killed=$((killed + 1))
    # The first failing test, as `---- NAME stdout ----` in the report (a timeout has none).
    how=$(grep -m1 -oE '^---- [A-Za-z0-9_:]+ stdout ----' "$work/log" | sed 's/^---- //; s/ stdout ----$//' || true)
    [[ -n "$how" ]] || how="$(tail -n 1 "$work/log")"
    if [[ "$note" == equivalent:* ]]; then
      broken+=("$id: marked equivalent, but killed by $how")
    fi
    echo "killed      $id  <- $how"
  fi
done < <(tr '\t' '\037' <"$catalogue")

live=$((total - equivalent - ${#broken[@]}))
echo
echo "mutants: $killed of $live killed ($total in the catalogue, $equivalent equivalent, ${#broken[@]} broken) in $(($(date +%s) - start)) s"
for s in "${survivors[@]}"; do echo "survivor: $s"; done
for b in "${broken[@]}"; do echo "broken: $b"; done
[[ ${#survivors[@]} -eq 0 && ${#broken[@]} -eq 0 ]]
