#!/usr/bin/env bash
# Mutation testing (see TESTING.md): cargo-mutants for the Rust crates, mutmut for the
# Python package. Not part of CI: run it by hand before a release and on every change to
# the physics. Installs the tools on demand (cargo-mutants with `cargo install --locked`,
# mutmut into .venv).
#
#   bash scripts/mutants.sh FILE...            mutate these files (.rs and/or .py)
#   bash scripts/mutants.sh --in-diff [BASE]   mutate only the lines changed since BASE
#                                              (default: the merge base with main)
#   bash scripts/mutants.sh --list FILE...     list the Rust mutants, run nothing
#
# Environment:
#   MUTANTS_JOBS     parallel cargo-mutants jobs (default 1: the machine is shared)
#   MUTANTS_TIMEOUT  test timeout per mutant, s (default 120)
#   MUTANTS_SHARD    run one shard only, e.g. 0/2 (default: all mutants)
#   MUTANTS_SHARDING how shards are cut: slice (consecutive ranges, the default) or
#                    round-robin (mutant i on shard i % n: a systematic sample of 1 in n
#                    spread over every file, what the crate-wide scores use)
#   MUTANTS_TESTS    cargo test arguments for every mutant (default: the whole package of
#                    the mutated file). E.g. `-p uamkit-core --lib -- arm:: plant::` runs
#                    only the arm and plant unit tests (about 10 s instead of minutes).
#   MUTANTS_IN_PLACE 1: mutate the files in this tree and build in its target/ (no copy,
#                    no rebuild of the dependencies; what .ci/run uses on its throwaway
#                    clone). An interrupted run can leave a mutated file: not for a tree
#                    with work in it (default: a scratch copy of the tree)
#   MUTANTS_OUT      output directory (default target/mutants; reports in mutants.out/)
#   MUTMUT_TESTS     pytest arguments for every Python mutant (default: tests), e.g.
#                    `tests/test_sweep.py`
#   MUTANTS_ARGS     further cargo-mutants options, e.g. `--re rest_to_rest` (only the
#                    mutants whose name matches) or `--exclude-re '::fmt'`
#
# Exit status: 0 when every mutant was caught (or unviable), 2 when some were missed,
# other values on errors (as cargo-mutants reports them).
set -euo pipefail
cd "$(dirname "$0")/.."

jobs=${MUTANTS_JOBS:-1}
timeout=${MUTANTS_TIMEOUT:-120}
out=${MUTANTS_OUT:-target/mutants}
list=0
diff_base=""
in_diff=0
files=()

usage() {
  sed -n '2,33p' "$0" | sed 's/^# \{0,1\}//'
  exit "${1:-0}"
}

while [ $# -gt 0 ]; do
  case "$1" in
    -h | --help) usage 0 ;;
    --list) list=1 ;;
    --in-diff)
      in_diff=1
      if [ $# -gt 1 ] && [ "${2#-}" = "$2" ] && git rev-parse --verify -q "$2^{commit}" >/dev/null; then
        diff_base=$2
        shift
      fi
      ;;
    -*)
      echo "mutants.sh: unknown option $1" >&2
      usage 64
      ;;
    *) files+=("$1") ;;
  esac
  shift
done

if [ "$in_diff" = 1 ] && [ ${#files[@]} -gt 0 ]; then
  echo "mutants.sh: give either --in-diff or files, not both" >&2
  exit 64
fi
if [ "$in_diff" = 0 ] && [ ${#files[@]} -eq 0 ]; then
  usage 64
fi

ensure_cargo_mutants() {
  if ! cargo mutants --version >/dev/null 2>&1; then
    echo "== installing cargo-mutants (cargo install --locked cargo-mutants)"
    cargo install --locked cargo-mutants
  fi
}

ensure_mutmut() {
  if [ ! -x .venv/bin/python ]; then
    echo "mutants.sh: .venv is missing; run 'bash scripts/install.sh --test' first" >&2
    exit 1
  fi
  # mutmut 2 takes the files and the runner on the command line and mutates in place;
  # mutmut 3 needs a configuration section in pyproject.toml and a src layout.
  if ! .venv/bin/python -c 'import mutmut' >/dev/null 2>&1; then
    echo "== installing mutmut into .venv"
    .venv/bin/python -m pip install -q 'mutmut>=2.5,<3'
  fi
}

# cargo test arguments: MUTANTS_TESTS split on spaces (an array for set -u safety).
test_args=()
if [ -n "${MUTANTS_TESTS:-}" ]; then
  read -r -a test_args <<<"$MUTANTS_TESTS"
fi

run_cargo_mutants() {
  # "$@": the file selection (-f FILE ... or --in-diff PATCH).
  ensure_cargo_mutants
  local args=(--timeout "$timeout" -o "$out")
  [ -n "${MUTANTS_SHARD:-}" ] && args+=(--shard "$MUTANTS_SHARD")
  [ -n "${MUTANTS_SHARDING:-}" ] && args+=(--sharding "$MUTANTS_SHARDING")
  if [ -n "${MUTANTS_ARGS:-}" ]; then
    local extra=()
    read -r -a extra <<<"$MUTANTS_ARGS"
    args+=("${extra[@]}")
  fi
  if [ "$list" = 1 ]; then
    cargo mutants --list "${args[@]}" "$@"
    return 0
  fi
  if [ "${MUTANTS_IN_PLACE:-0}" = 1 ]; then
    args+=(--in-place) # one tree: one job
  else
    args+=(--jobs "$jobs")
    # Reuse this tree's build products in the scratch copy.
    [ -d target/debug ] && args+=(--copy-target=true)
  fi
  local rc=0
  if [ ${#test_args[@]} -gt 0 ]; then
    cargo mutants "${args[@]}" "$@" -- "${test_args[@]}" || rc=$?
  else
    cargo mutants "${args[@]}" "$@" || rc=$?
  fi
  echo "== cargo-mutants report: $out/mutants.out/ (missed.txt, caught.txt, outcomes.json)"
  return "$rc"
}

run_mutmut() {
  # "$@": Python files under python/uamkit.
  ensure_mutmut
  local site so link=()
  # The tests import uamkit; point them at the sources being mutated, with the compiled
  # extension of the installed package linked in beside them (gitignored, removed after).
  site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
  for so in "$site"/uamkit/_core*.so; do
    [ -e "$so" ] || continue
    if [ ! -e "python/uamkit/$(basename "$so")" ]; then
      ln -s "$so" "python/uamkit/$(basename "$so")"
      link+=("python/uamkit/$(basename "$so")")
    fi
  done
  if [ -d "$site/uamkit/_fmu" ] && [ ! -e python/uamkit/_fmu/libuamkit_fmu.so ]; then
    mkdir -p python/uamkit/_fmu
    ln -s "$site/uamkit/_fmu/libuamkit_fmu.so" python/uamkit/_fmu/libuamkit_fmu.so
    link+=(python/uamkit/_fmu/libuamkit_fmu.so)
  fi
  cleanup_links() { [ ${#link[@]} -gt 0 ] && rm -f "${link[@]}"; return 0; }
  trap cleanup_links EXIT
  local paths
  paths=$(
    IFS=,
    echo "$*"
  )
  local rc=0
  # mutmut's results live in .mutmut-cache (untracked): cleared before each run so that
  # it starts from the files as they are, kept after it for `mutmut show <id>`.
  rm -f .mutmut-cache
  PYTHONPATH=python .venv/bin/python -m mutmut run --paths-to-mutate "$paths" \
    --tests-dir tests \
    --runner "env PYTHONPATH=python .venv/bin/python -m pytest -x -q -p no:cacheprovider ${MUTMUT_TESTS:-tests}" \
    --simple-output || rc=$?
  .venv/bin/python -m mutmut results || true
  echo "== mutmut: '.venv/bin/python -m mutmut show <id>' shows a mutant; delete .mutmut-cache when done"
  cleanup_links
  trap - EXIT
  # mutmut 2's exit status is a bit field: 1 a fatal error, 2 surviving mutants, 4
  # survivors by timeout, 8 suspicious (slow) mutants.
  if [ $((rc & 1)) -ne 0 ]; then return 1; fi
  if [ $((rc & 14)) -ne 0 ]; then return 2; fi
  return 0
}

rs=()
py=()
if [ "$in_diff" = 1 ]; then
  base=${diff_base:-$(git merge-base HEAD main 2>/dev/null || echo HEAD~1)}
  mkdir -p "$out"
  patch="$out/in-diff.patch"
  git diff "$base" -- '*.rs' >"$patch"
  if [ -s "$patch" ]; then rs=(--in-diff "$patch"); fi
  while IFS= read -r f; do
    [ -f "$f" ] && py+=("$f")
  done < <(git diff --name-only "$base" -- 'python/uamkit/*.py')
  if [ ${#rs[@]} -eq 0 ] && [ ${#py[@]} -eq 0 ]; then
    echo "mutants.sh: no Rust or Python source changed since $base"
    exit 0
  fi
else
  for f in "${files[@]}"; do
    case "$f" in
      *.rs) rs+=(-f "$f") ;;
      *.py) py+=("$f") ;;
      *)
        echo "mutants.sh: $f is neither .rs nor .py" >&2
        exit 64
        ;;
    esac
  done
fi

status=0
if [ ${#rs[@]} -gt 0 ]; then
  run_cargo_mutants "${rs[@]}" || status=$?
fi
if [ ${#py[@]} -gt 0 ] && [ "$list" = 0 ]; then
  run_mutmut "${py[@]}" || { rc=$?; [ "$status" = 0 ] && status=$rc; }
fi
exit "$status"
