#!/usr/bin/env bash
# The CI step of mutation testing (see TESTING.md): mutate the Rust product code that the
# commit under test changed (HEAD against its first parent, or against BASE), in the two
# crates with a mutation target (uamkit-core, uamkit-control), if that fits the budget.
#
#   bash scripts/mutants-ci.sh [BASE]
#
# Each crate's mutants run first with the unit tests of the touched modules (seconds per
# mutant), then the ones those missed run again with all of the crate's unit tests (the
# doctests, minutes in a debug build, are left to a run by hand). A mutant
# that is still missed fails the step, unless it is listed in .cargo/mutants-equivalent.txt
# (its name as `cargo mutants --list` prints it; TESTING.md gives the reason for each).
#
# Environment:
#   MUTANTS_CI_MAX   most mutants the step runs (default 20); above it the step prints how
#                    to run them by hand and passes: CI stays within a few minutes
#   MUTANTS_TIMEOUT  test timeout per mutant in stage 1, s (default 120, as in
#                    scripts/mutants.sh); stage 2 allows 300 s (all of the crate's unit
#                    tests take about 30 s in a debug build)
#
# Exit status: 0 when every mutant was caught, unviable or listed as equivalent (or there
# was nothing to mutate, or too much), 2 when a mutant was missed, others on errors.
set -euo pipefail
cd "$(dirname "$0")/.."

base=${1:-HEAD~1}
max=${MUTANTS_CI_MAX:-20}
out_root=target/mutants-ci
equivalent=.cargo/mutants-equivalent.txt

if ! git rev-parse --verify -q "$base^{commit}" >/dev/null; then
  echo "mutants-ci: $base is not a commit (a clone without history?): nothing to compare"
  exit 0
fi

# Files of one crate's product code changed since BASE (test modules excluded, as in
# .cargo/mutants.toml).
changed_files() {
  git diff --name-only "$base" -- "rust/$1/src/*.rs" |
    grep -v -E '(^|/)(tests|reference_tests)\.rs$' || true
}

# The cargo test filter for the touched modules of uamkit-core: `src/plant/mass.rs` is
# tested by `plant::`; a file at the top of src/ (lib.rs, error.rs, math.rs) by all of them.
core_filters() {
  local f m filters=()
  for f in "$@"; do
    m=${f#rust/uamkit-core/src/}
    case "$m" in
      */*) m=${m%%/*} ;;
      *) return 0 ;; # a top-level file: no filter, every unit test
    esac
    case " ${filters[*]-} " in *" $m:: "*) ;; *) filters+=("$m::") ;; esac
  done
  echo "${filters[*]-}"
}

crates=()
total=0
mkdir -p "$out_root"
for crate in uamkit-core uamkit-control; do
  mapfile -t files < <(changed_files "$crate")
  [ ${#files[@]} -gt 0 ] || continue
  git diff "$base" -- "${files[@]}" >"$out_root/$crate.patch"
  n=$(MUTANTS_ARGS="--in-diff $out_root/$crate.patch" bash scripts/mutants.sh --list "${files[@]}" | grep -c . || true)
  echo "mutants-ci: $crate: ${#files[@]} file(s) changed since $base, $n mutant(s) in the changed lines"
  if [ "$n" -gt 0 ]; then
    crates+=("$crate")
    total=$((total + n))
  fi
done

if [ "$total" -eq 0 ]; then
  echo "mutants-ci: no mutants in the Rust product code changed since $base"
  exit 0
fi
if [ "$total" -gt "$max" ]; then
  echo "mutants-ci: $total mutants exceed the CI budget of $max (MUTANTS_CI_MAX); not run."
  echo "mutants-ci: run them by hand: bash scripts/mutants.sh --in-diff $base"
  exit 0
fi

status=0
for crate in "${crates[@]}"; do
  mapfile -t files < <(changed_files "$crate")
  patch="$out_root/$crate.patch"
  out="$out_root/$crate"
  rm -rf "$out"
  if [ "$crate" = uamkit-core ]; then
    # The unit tests only, built alone (`--cargo-arg=--lib`: no examples, benches or
    # doctests built for every mutant).
    lib="--cargo-arg=--lib"
    read -r -a filters <<<"$(core_filters "${files[@]}")"
    narrow="-p uamkit-core"
    [ ${#filters[@]} -gt 0 ] && narrow="$narrow -- ${filters[*]}"
  else
    lib=""
    narrow="-p $crate"
  fi
  echo "mutants-ci: $crate: stage 1, tests: $narrow $lib"
  rc=0
  MUTANTS_OUT=$out MUTANTS_TESTS=$narrow MUTANTS_ARGS="--in-diff $patch $lib" \
    bash scripts/mutants.sh "${files[@]}" || rc=$?
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 2 ]; then
    echo "mutants-ci: cargo-mutants failed (exit $rc)" >&2
    exit "$rc"
  fi
  if [ "$rc" -eq 2 ]; then
    echo "mutants-ci: $crate: stage 2, the missed ones with all of the crate's unit tests"
    rc=0
    MUTANTS_OUT=$out MUTANTS_TIMEOUT=300 MUTANTS_TESTS="-p $crate" MUTANTS_ARGS="--in-diff $patch --iterate --baseline skip $lib" \
      bash scripts/mutants.sh "${files[@]}" || rc=$?
    if [ "$rc" -ne 0 ] && [ "$rc" -ne 2 ]; then
      echo "mutants-ci: cargo-mutants failed (exit $rc)" >&2
      exit "$rc"
    fi
  fi
  if [ -s "$out/mutants.out/timeout.txt" ]; then
    echo "mutants-ci: $crate: timed out (counted as caught; a slow machine, or a mutant that loops):"
    sed 's/^/  /' "$out/mutants.out/timeout.txt"
  fi
  missed="$out/mutants.out/missed.txt"
  [ -s "$missed" ] || continue
  unlisted=$(grep -v -x -F -f <(grep -v -E '^(#|$)' "$equivalent" || true) "$missed" || true)
  if [ -n "$unlisted" ]; then
    echo "mutants-ci: $crate: missed mutants (kill them with a test, or list them as equivalent in $equivalent with the reason in TESTING.md):" >&2
    echo "$unlisted" | sed 's/^/  /' >&2
    status=2
  else
    echo "mutants-ci: $crate: every missed mutant is listed as equivalent"
  fi
done
exit "$status"
