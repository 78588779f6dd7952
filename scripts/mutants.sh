#!/usr/bin/env bash
# Mutation harness of the kernel tests (docs/testing.md), in two parts.
#
# Shaders: applies each mutant of the catalogue (tests/mutants.tsv: shader, text to find,
# replacement, the bug it stands for) to a copy of shaders/, runs `cargo test --release --test
# kernels` with TEN_SHADER_DIR pointing at the copy (the engine then builds its pipelines from
# there: a mutant costs a test run, not a rebuild); only a failed `*_matches_*` test counts as a
# kill (a timeout or a pipeline error does not).
#
# Launchers: applies each mutant of tests/mutants_launchers.tsv (same format, a file under
# src/kernels/) to the source in place (restored afterwards, whatever happens), rebuilds the
# kernel tests incrementally and runs the kernel's own `<stem>_matches_cpu*` tests; only a failed
# one of those counts as a kill (a timeout or a build failure does not).
#
# Prints the kill rate and every survivor. Exits 1 on a survivor, on a mutant that is not valid
# (WGSL, Rust) or whose text is not found exactly once, or when the unmutated code fails.
#
#   bash scripts/mutants.sh [--shaders|--launchers|--ci] [CATALOGUE]   # default: both, in full
#
# --ci (what .ci/run runs, to stay within its budget): every shader mutant; of the launchers, the
# first mutant of each file and every mutant of a file that differs from HEAD~1 (all of them when
# HEAD~1 is unknown). Run it without a flag before changing a launcher.
#
# Needs cargo, perl (for literal find-and-replace) and an adapter (lavapipe in CI).
set -euo pipefail
cd "$(dirname "$0")/.."
part=all
launcher_set=all
case "${1:-}" in
  --shaders) part=shaders; shift ;;
  --launchers) part=launchers; shift ;;
  --ci) launcher_set=ci; shift ;;
  --all) shift ;;
esac
catalogue=${1:-tests/mutants.tsv}
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
# Kernel tuning never runs in tests; the variable keeps a stray cache out of the timings.
export TEN_TUNE=off

work=$(mktemp -d)
restore=()
cleanup() {
  for f in "${restore[@]}"; do cp "$work/orig/$f" "$f"; done
  rm -rf "$work"
}
trap cleanup EXIT

# A mutant the tests did not kill: equivalent when its note says so, else a survivor (counted in
# the caller's `equivalent` and `survivors`).
survived() {
  if [[ "$2" == equivalent:* ]]; then
    equivalent=$((equivalent + 1))
    echo "equivalent  $1 (${2#equivalent: })"
  else
    survivors+=("$1")
    echo "SURVIVED    $1"
  fi
}

shaders() {
cargo test --release --test kernels --test shaders --no-run --quiet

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
  local test_rc=0
  run_tests "$work/m" "$work/log" || test_rc=$?
  # A kill is a failed comparison: a `*_matches_*` test (a kernel against its CPU twin or a
  # golden) that failed. A timeout (124), a pipeline error or another test's failure alone is
  # not one: the mutant is reported as a survivor with what happened.
  how=$(grep -oE '^---- [A-Za-z0-9_:]+ stdout ----' "$work/log" | sed 's/^---- //; s/ stdout ----$//' | grep -m1 -F _matches_ || true)
  if [[ "$test_rc" == 0 ]]; then
    survived "$id" "$note"
  elif [[ "$test_rc" != 124 && -n "$how" ]]; then
    killed=$((killed + 1))
    if [[ "$note" == equivalent:* ]]; then
      broken+=("$id: marked equivalent, but killed by $how")
    fi
    echo "killed      $id  <- $how"
  else
    other=$(grep -m1 -oE '^---- [A-Za-z0-9_:]+ stdout ----' "$work/log" | sed 's/^---- //; s/ stdout ----$//' || true)
    [[ "$test_rc" == 124 ]] && other="timed out"
    survivors+=("$id (failed without a failing *_matches_* test: ${other:-$(tail -n 1 "$work/log")})")
    echo "SURVIVED    $id (no failing *_matches_* test: ${other:-exit $test_rc})"
  fi
done < <(tr '\t' '\037' <"$catalogue")

live=$((total - equivalent - ${#broken[@]}))
echo
echo "mutants: $killed of $live killed ($total in the catalogue, $equivalent equivalent, ${#broken[@]} broken) in $(($(date +%s) - start)) s"
for s in "${survivors[@]}"; do echo "survivor: $s"; done
for b in "${broken[@]}"; do echo "broken: $b"; done
[[ ${#survivors[@]} -eq 0 && ${#broken[@]} -eq 0 ]]
}

# The tests a launcher mutant of src/kernels/FILE runs, whose `*_matches_cpu*` ones it must fail:
# those named after the file's stem (winograd: winograd_* and winograd_filter_*); mod.rs (grids for
# all) every one; conv2d_pack.rs conv2d's (it packs their filters).
launcher_filter() {
  local stem
  stem=$(basename "$1" .rs)
  case "$stem" in
    mod) echo "_matches_cpu" ;;
    conv2d_pack) echo "conv2d" ;;
    *) echo "$stem" ;;
  esac
}

launchers() {
  local cat=${LAUNCHER_CATALOGUE:-tests/mutants_launchers.tsv}
  # Incremental release builds: a mutant recompiles the crate in about 20 s instead of 45.
  export CARGO_PROFILE_RELEASE_INCREMENTAL=true
  mkdir -p "$work/orig/src/kernels"
  if ! cargo test --release --quiet --test kernels -- _matches_cpu >"$work/clean.log" 2>&1; then
    echo "mutants: the kernel tests fail on the unmutated launchers:" >&2
    tail -n 30 "$work/clean.log" >&2
    return 1
  fi
  local total=0 killed=0 equivalent=0 line_no=0 start
  local survivors=() broken=()
  # --ci: the files changed since HEAD~1 (all, when there is no HEAD~1), and the files already
  # sampled once.
  local changed=() seen=" "
  if [[ "$launcher_set" == ci ]]; then
    if git rev-parse -q --verify HEAD~1 >/dev/null 2>&1; then
      mapfile -t changed < <(git diff --name-only HEAD~1 -- src/kernels)
    else
      launcher_set=all
    fi
  fi
  start=$(date +%s)
  while IFS=$'\x1f' read -r file find replace bug note; do
    line_no=$((line_no + 1))
    [[ -z "$file" || "$file" == \#* ]] && continue
    local id="$cat:$line_no $file: $bug"
    if [[ "$launcher_set" == ci && "$seen" == *" $file "* && " ${changed[*]-} " != *" $file "* ]]; then
      continue
    fi
    seen+="$file "
    total=$((total + 1))
    if [[ "$file" != src/kernels/*.rs || ! -f "$file" ]]; then
      broken+=("$id: not a file under src/kernels/")
      continue
    fi
    local count
    count=$(FIND="$find" perl -0ne '$c = () = /\Q$ENV{FIND}\E/g; print $c' "$file")
    if [[ "$count" != 1 ]]; then
      broken+=("$id: the text to find occurs $count times")
      continue
    fi
    [[ -f "$work/orig/$file" ]] || { cp "$file" "$work/orig/$file"; restore+=("$file"); }
    FIND="$find" REPL="$replace" perl -0pi -e 's/\Q$ENV{FIND}\E/$ENV{REPL}/' "$file"
    local filter
    filter=$(launcher_filter "$file")
    if ! cargo build --release --quiet --test kernels >"$work/log" 2>&1; then
      broken+=("$id: does not compile ($(grep -m1 -E '^error' "$work/log" || true))")
    elif TEN_TUNE=off timeout 300 cargo test --release --quiet --test kernels -- "$filter" >"$work/log" 2>&1; then
      survived "$id" "$note"
    else
      # The first failed test that is one of the file's own `*_matches_cpu*` (failures are
      # listed as they end, so another of its tests may come first).
      local how
      how=$(grep -oE '^---- [A-Za-z0-9_:]+ stdout ----' "$work/log" | sed 's/^---- //; s/ stdout ----$//' \
        | grep -F -- "$filter" | grep -m1 -F _matches_cpu || true)
      if [[ -n "$how" ]]; then
        killed=$((killed + 1))
        echo "killed      $id  <- $how"
      else
        survivors+=("$id (failed without a failing $filter test: $(tail -n 1 "$work/log"))")
        echo "SURVIVED    $id (no failing $filter test)"
      fi
    fi
    cp "$work/orig/$file" "$file"
  done < <(tr '\t' '\037' <"$cat")
  local live=$((total - equivalent - ${#broken[@]}))
  echo
  echo "launcher mutants ($launcher_set): $killed of $live killed ($total run, $equivalent equivalent, ${#broken[@]} broken) in $(($(date +%s) - start)) s"
  for s in "${survivors[@]}"; do echo "survivor: $s"; done
  for b in "${broken[@]}"; do echo "broken: $b"; done
  [[ ${#survivors[@]} -eq 0 && ${#broken[@]} -eq 0 ]]
}

rc=0
if [[ "$part" != launchers ]]; then shaders || rc=1; fi
if [[ "$part" != shaders ]]; then launchers || rc=1; fi
exit $rc
