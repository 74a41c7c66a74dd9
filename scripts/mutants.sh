#!/usr/bin/env bash
# Mutation testing (see TESTING.md): cargo-mutants for the Rust crates, mutmut 3 for the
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
#   MUTANTS_OUT      output directory (default target/mutants; reports in mutants.out/,
#                    Python: in mutmut/, see below)
#   MUTMUT_SAMPLE    Python: run a seeded random sample of the files' mutants, START:COUNT
#                    of one shuffled list (e.g. 0:500; 500:500 is a disjoint second
#                    sample); default: all of them
#   MUTMUT_SEED      the seed of that shuffle (default 17)
#   MUTMUT_RESET=1   Python: start from scratch (delete mutmut's work folder and results)
#   MUTMUT_TESTS     Python: the test files or node ids mutmut may run, instead of all of
#                    tests/ (e.g. `tests/cli`): a module's
#                    mutants against its own tests, minutes instead of an hour. The
#                    package score uses the default.
#   MUTANTS_ARGS     further cargo-mutants options, e.g. `--re rest_to_rest` (only the
#                    mutants whose name matches) or `--exclude-re '::fmt'`
#
# Python files: mutmut 3 ([tool.mutmut] in pyproject.toml) in the staging folder
# $MUTANTS_OUT/mutmut, against the sources with the installed package's compiled
# extension (run `bash scripts/install.sh --test` first). Reports: summary.txt (counts),
# missed.txt (survived and untested mutants), status.tsv (every selected mutant);
# `.venv/bin/python -m mutmut show NAME` run in that folder shows one. A rerun tests the
# selected mutants again and reuses mutmut's map of which tests reach which function
# (MUTMUT_RESET=1 starts from scratch).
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
  sed -n '2,49p' "$0" | sed 's/^# \{0,1\}//'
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
  # Pinned: run_mutmut drives mutmut's own functions (create_mutants, the trampoline, the
  # source copy), which are not a public API and may change in any release.
  if ! .venv/bin/python -c 'import mutmut, sys; sys.exit(mutmut.__version__ != "3.10.0")' \
    >/dev/null 2>&1; then
    echo "== installing mutmut 3.10.0 into .venv"
    .venv/bin/python -m pip install -q 'mutmut==3.10.0'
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
  local repo stage site py f mod rc=0
  repo=$(pwd)
  py="$repo/.venv/bin/python"
  mkdir -p "$out"
  stage="$(cd "$out" && pwd)/mutmut"
  [ "${MUTMUT_RESET:-0}" = 1 ] && rm -rf "$stage"
  mkdir -p "$stage"
  # mutmut wants the package under src/ and reads its configuration and the test inputs
  # from the folder it runs in: a staging folder of links (it copies them into mutants/).
  ln -sfn "$repo/python" "$stage/src"
  for f in tests pyproject.toml docs README.md benchmarks examples; do
    rm -f "$stage/$f"
    ln -sfn "$repo/$f" "$stage/$f"
  done
  if [ -n "${MUTMUT_TESTS:-}" ]; then
    # The same configuration with the test selection narrowed to MUTMUT_TESTS (the
    # marker expression stays).
    rm -f "$stage/pyproject.toml"
    MUTMUT_TESTS=$MUTMUT_TESTS "$py" - "$repo/pyproject.toml" "$stage/pyproject.toml" <<'PY' || return 1
import json, os, sys
from pathlib import Path

text = Path(sys.argv[1]).read_text("utf-8")
line = '\n    "tests",\n'
if text.count(line) != 1:
    sys.exit("mutants.sh: [tool.mutmut] in pyproject.toml has no single '\"tests\",' entry")
paths = "".join(f"\n    {json.dumps(t)}," for t in os.environ["MUTMUT_TESTS"].split())
Path(sys.argv[2]).write_text(text.replace(line, paths + "\n"), "utf-8")
PY
  fi
  # The compiled extension and the FMU library of the installed package, beside the
  # mutated sources (mutmut copies only what is under python/ and skips what exists).
  site=$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
  mkdir -p "$stage/mutants/src/uamkit/_fmu"
  for f in "$site"/uamkit/_core*.so; do
    [ -e "$f" ] && ln -sfn "$f" "$stage/mutants/src/uamkit/$(basename "$f")"
  done
  if [ -e "$site/uamkit/_fmu/libuamkit_fmu.so" ]; then
    ln -sfn "$site/uamkit/_fmu/libuamkit_fmu.so" "$stage/mutants/src/uamkit/_fmu/"
  fi
  # mutmut names a mutant module.x_function__mutmut_N (xǁClassǁmethod for methods).
  local patterns=()
  for f in "$@"; do
    case "$f" in
      python/uamkit/*.py) ;;
      *)
        echo "mutants.sh: $f: mutmut mutates python/uamkit/**/*.py only" >&2
        return 64
        ;;
    esac
    mod=${f#python/}
    mod=${mod%.py}
    mod=${mod//\//.}
    mod=${mod%.__init__}
    patterns+=("$mod.x[_ǁ]*")
  done
  # Subprocesses the tests start (`python -m uamkit.cli`) import the mutated copy too;
  # mutmut hands them the active mutant in MUTANT_UNDER_TEST.
  export PYTHONPATH="$stage/mutants/src"
  # type_check_command runs mypy (the .venv's) over the mutants before any test.
  export PATH="$repo/.venv/bin:$PATH"
  # Generate the mutants (no tests run) and select this run's names: every mutant of the
  # files, or MUTMUT_SAMPLE=START:COUNT of their seeded shuffle.
  (cd "$stage" && MUTMUT_SAMPLE=${MUTMUT_SAMPLE:-} MUTMUT_SEED=${MUTMUT_SEED:-17} \
    "$py" - "${patterns[@]}" >"$stage/generate.log") <<'PY' || return 1
import fnmatch, json, os, random, sys
from pathlib import Path

from mutmut.__main__ import create_mutants
from mutmut.mutation.trampoline import set_mutant_under_test
from mutmut.utils.file_utils import copy_also_copy_files, copy_src_dir, setup_source_paths

set_mutant_under_test("mutant_generation")
copy_src_dir()
copy_also_copy_files()
setup_source_paths()
create_mutants(1)
names = sorted(
    key
    for meta in Path("mutants/src").rglob("*.py.meta")
    for key in json.loads(meta.read_text("utf-8"))["exit_code_by_key"]
    if any(fnmatch.fnmatchcase(key, p) for p in sys.argv[1:])
)
sample = os.environ["MUTMUT_SAMPLE"]
if sample:
    start, count = (int(x) for x in sample.split(":"))
    random.Random(int(os.environ["MUTMUT_SEED"])).shuffle(names)
    names = sorted(names[start : start + count])
print(f"== mutmut: {len(names)} mutants selected", file=sys.stderr)
Path("selected.txt").write_text("".join(f"{n}\n" for n in names), "utf-8")
PY
  local names=()
  mapfile -t names <"$stage/selected.txt"
  if [ ${#names[@]} -eq 0 ]; then
    echo "mutants.sh: no Python mutants in $*" >&2
    return 0
  fi
  (cd "$stage" && "$py" -m mutmut run --max-children "$jobs" "${names[@]}") >"$stage/run.log" 2>&1 || rc=$?
  # mutmut prints a progress line per mutant: keep the end of the log in view.
  tail -c 2000 "$stage/run.log" | tr '\r' '\n' | tail -n 25
  (cd "$stage" && "$py" -) <<'PY' || { [ "$rc" = 0 ] && rc=1; }
import collections, json, sys
from pathlib import Path

from mutmut.stats import status_by_exit_code

selected = set(Path("selected.txt").read_text("utf-8").split())
code = {}
for meta in Path("mutants/src").rglob("*.py.meta"):
    code.update(json.loads(meta.read_text("utf-8"))["exit_code_by_key"])
status = {name: status_by_exit_code[code.get(name)] for name in sorted(selected)}
with open("status.tsv", "w", encoding="utf-8") as f:
    f.writelines(f"{name}\t{s}\n" for name, s in status.items())
missed = [n for n, s in status.items() if s in ("survived", "no tests")]
Path("missed.txt").write_text("".join(f"{n}\n" for n in missed), "utf-8")
counts = collections.Counter(status.values())
caught_as = ("killed", "timeout", "segfault", "caught by type check")
caught = sum(counts[s] for s in caught_as)
viable = caught + len(missed)
lines = [f"{s}: {n}" for s, n in sorted(counts.items())]
lines.append(f"score: {caught}/{viable} = {100 * caught / max(viable, 1):.1f} %")
Path("summary.txt").write_text("\n".join(lines) + "\n", "utf-8")
print("\n".join(lines))
sys.exit(2 if missed or set(counts) - set(caught_as) else 0)
PY
  echo "== mutmut report: $stage/ (summary.txt, missed.txt, status.tsv, run.log);" \
    "'cd $stage && $py -m mutmut show NAME' shows one"
  return "$rc"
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
