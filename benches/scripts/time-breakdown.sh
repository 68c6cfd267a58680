#!/usr/bin/env bash
# Where the *time* of repeated runs goes: RHS, Jacobian, LU (factorisations and
# solves, real and complex) and everything else (solver overhead), as shares of
# the time inside `run_hybrid`, from `perf record` samples (cpu-clock, with
# DWARF call graphs) of `paper-repro work-precision` restricted to one method
# and one tolerance (each timing there repeats the run for at least 150 ms).
# Complements overhead.sh: instruction counts are exact but not time (a dot
# product with fewer instructions can be slower than an axpy with more).
#
#   benches/scripts/time-breakdown.sh MODEL METHOD RTOL [REPEATS]
#   e.g. benches/scripts/time-breakdown.sh hires rodas5p 1e-8
#
# Needs perf (Debian's linux-perf; the cpu-clock event works without hardware
# counters) and a release build (`cargo build --release -p paper-repro`).
set -euo pipefail
[ $# -ge 3 ] || { echo "usage: $0 MODEL METHOD RTOL [REPEATS]" >&2; exit 2; }
model=$1 method=$2 rtol=$3 repeats=${4:-5}
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=${BIN:-$root/target/release/paper-repro}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
perf record -q -e cpu-clock -F 10000 --call-graph dwarf -o "$work/perf.data" -- \
  sh -c "for i in \$(seq $repeats); do '$bin' work-precision --model $model --methods $method --rtols $rtol --out '$work/wp' >/dev/null; done" \
  2>/dev/null
perf script -i "$work/perf.data" -F comm,ip,sym 2>/dev/null >"$work/samples"
python3 - "$work/samples" "$model" "$method" "$rtol" <<'PY'
import re, sys
# One sample per blank-line-separated block: a header line, then its frames,
# innermost first. A sample counts if `run_hybrid` is on its stack; it goes to
# the first (innermost) frame that is RHS, Jacobian or LU work, else to "rest".
kinds = [
    ("lu", re.compile(r"linalg(_complex)?::(Complex)?Lu::(factor|solve_in_place)|small_lu::")),
    ("jacobian", re.compile(r"OdeProblem>::jacobian|fd::jacobian")),
    ("rhs", re.compile(r"OdeProblem>::rhs")),
]
counts = {"lu": 0, "jacobian": 0, "rhs": 0, "rest": 0}
block = []
def flush():
    frames = block[1:]
    if frames and any("run_hybrid" in f for f in frames):
        for f in frames:
            kind = next((k for k, pat in kinds if pat.search(f)), None)
            if kind:
                counts[kind] += 1
                break
        else:
            counts["rest"] += 1
for line in open(sys.argv[1], errors="replace"):
    if line.strip():
        block.append(line)
    else:
        flush()
        block = []
flush()
total = sum(counts.values())
pct = lambda k: 100.0 * counts[k] / max(total, 1)
print(f"{sys.argv[2]} {sys.argv[3]} rtol {sys.argv[4]} (time, {total} samples in run_hybrid): "
      f"rhs {pct('rhs'):.1f} %, jacobian {pct('jacobian'):.1f} %, lu {pct('lu'):.1f} %, rest {pct('rest'):.1f} %")
PY
