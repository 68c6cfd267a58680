#!/usr/bin/env bash
# Where the instructions of one `paper-repro simulate` run go: RHS, Jacobian,
# LU (factorisations and solves, real and complex) and everything else (solver
# overhead), as inclusive callgrind instruction counts under `run_hybrid`.
# Instruction counts are exact and repeatable, unlike timings on a shared machine.
#
#   benches/scripts/overhead.sh MODEL METHOD RTOL ATOL [more simulate args]
#   e.g. benches/scripts/overhead.sh hires rodas5p 1e-8 1e-12 --samples 2
#
# Needs valgrind and a release build (`cargo build --release -p paper-repro`;
# the release profile keeps debug info, so functions keep their names).
set -euo pipefail
[ $# -ge 4 ] || { echo "usage: $0 MODEL METHOD RTOL ATOL [simulate args]" >&2; exit 2; }
model=$1 method=$2 rtol=$3 atol=$4
shift 4
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=$root/target/release/paper-repro
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
[ -n "${KEEP:-}" ] && trap - EXIT && echo "work files in $work" >&2
valgrind --tool=callgrind --callgrind-out-file="$work/cg" \
  "$bin" simulate --model "$model" --method "$method" --rtol "$rtol" --atol "$atol" --json "$@" \
  >"$work/out.json" 2>/dev/null
# One line per (file, function) entry: inclusive Ir <TAB> function. A function
# inlined into its caller is split over several entries; the largest one is the
# whole function (taken below).
callgrind_annotate --inclusive=yes --tree=none --threshold=100 --auto=no "$work/cg" 2>/dev/null |
  sed -nE 's/^ *([0-9,]+) +\([^)]*\) +[^:]+:([^[]*[^ []).*$/\1\t\2/p' | tr -d ',' >"$work/inc"
python3 - "$work/inc" "$work/out.json" "$model" "$method" "$rtol" <<'PY'
import json, re, sys
inc = {}
for line in open(sys.argv[1]):
    ir, name = line.rstrip("\n").split("\t", 1)
    inc[name] = max(inc.get(name, 0), int(ir))
def total(pattern):
    return sum(v for k, v in inc.items() if re.search(pattern, k))
run = total(r"hybrid::run_hybrid$")
rhs = total(r"as stickslip_solvers::problem::OdeProblem>::rhs$") - total(r"testset::\w+::\w+ as stickslip_solvers::problem::OdeProblem>::rhs$")
# The Jacobian: the problem's own routine, or (when it is not inlined there)
# fd::jacobian, which also clears the matrix first.
jac = max(total(r"contact::Smooth<P> as stickslip_solvers::problem::OdeProblem>::jacobian$"), total(r"stickslip_solvers::fd::jacobian$"))
lu = total(r"linalg(_complex)?::(Complex)?Lu::(factor|solve_in_place)$")
rest = run - rhs - jac - lu
stats = json.load(open(sys.argv[2]))["stats"]
pct = lambda x: 100.0 * x / run
print(f"{sys.argv[3]} {sys.argv[4]} rtol {sys.argv[5]}: run {run/1e6:.2f} M Ir, "
      f"rhs {pct(rhs):.1f} %, jacobian {pct(jac):.1f} %, lu {pct(lu):.1f} %, rest {pct(rest):.1f} % "
      f"({rest/max(stats['steps'],1):.0f} Ir/step); {stats}")
PY
