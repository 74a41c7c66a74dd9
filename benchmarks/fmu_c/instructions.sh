#!/usr/bin/env bash
# Instructions per call of the FMU entry points in the C harness under callgrind (exact,
# unlike the wall clock on a shared machine). Usage, by hand:
#   bash benchmarks/fmu_c/instructions.sh path/to/libuamkit_fmu.so
# Prints, per model, Ir per doStep (1 ms), per set of 4 inputs and per get of 12 outputs,
# and their sum (the closed-loop step).
set -euo pipefail
lib=$1
dir=$(mktemp -d)
cc -O2 -o "$dir/harness" "$(dirname "$0")/harness.c" -ldl
for model in plant trivial; do
  valgrind --tool=callgrind --toggle-collect=round_ns --callgrind-out-file="$dir/$model.out" \
    "$dir/harness" "$lib" 1 5000 "$model" > /dev/null 2>&1
  callgrind_annotate --inclusive=yes --threshold=100 "$dir/$model.out" 2> /dev/null | awk -v m="$model" '
    /:fmi2DoStep \[/ && !step { gsub(",", "", $1); step = $1 / 10000 }
    /:fmi2SetReal \[/ && !set { gsub(",", "", $1); set = $1 / 5000 }
    /:fmi2GetReal \[/ && !get { gsub(",", "", $1); get = $1 / 5000 }
    END { printf "%-8s doStep %6.0f  set4 %5.0f  get12 %5.0f  closed-loop step %6.0f Ir\n", m, step, set, get, step + set + get }'
done
rm -rf "$dir"
