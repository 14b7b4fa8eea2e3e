#!/usr/bin/env bash
# End-to-end benchmarks of `xsect run` (issue 4, items 6 and 7). By hand, not CI:
# needs ~10 GB free in $WORK and 10-20 minutes on 2 cores.
#
#   tools/bench-run.sh              # both parts
#   PART=speed tools/bench-run.sh   # item 7 only: 50M-point LAS, 1000 z-slices, 2 threads
#   PART=ooc   tools/bench-run.sh   # item 6 only: 100M points shuffled vs ordered, --memory 256MiB
#
# Knobs: WORK (scratch dir, default /tmp/xsect-bench-run), SPEED_POINTS (50000000),
#        OOC_POINTS (100000000), MEMORY (256MiB), THREADS (2), KEEP=1 keeps the clouds.
set -euo pipefail
cd "$(dirname "$0")/.."
WORK=${WORK:-/tmp/xsect-bench-run}
PART=${PART:-all}
SPEED_POINTS=${SPEED_POINTS:-50000000}
OOC_POINTS=${OOC_POINTS:-100000000}
MEMORY=${MEMORY:-256MiB}
THREADS=${THREADS:-2}
mkdir -p "$WORK"
cargo build --release --bins --example bench_run
GEN=target/release/xsect-gen
XSECT=target/release/xsect
BENCH=target/release/examples/bench_run

if [ "$PART" = all ] || [ "$PART" = speed ]; then
  echo "== speed: $SPEED_POINTS points, sphere r=50, z 0..100, thickness 0.1 (1000 slices), $THREADS threads"
  las="$WORK/speed-scanlines.las"
  [ -f "$las" ] || $GEN cloud --shape sphere --points "$SPEED_POINTS" --noise 0.05 --order scanlines -o "$las"
  $BENCH "$las" --thickness 0.1 --threads "$THREADS" --memory "${SPEED_MEMORY:-1GiB}"
  [ -n "${KEEP:-}" ] || rm -f "$las"
fi

if [ "$PART" = all ] || [ "$PART" = ooc ]; then
  echo "== out of core: $OOC_POINTS points, --memory $MEMORY, shuffled vs spatially ordered"
  for order in shuffled scanlines; do
    las="$WORK/ooc-$order.las"
    [ -f "$las" ] || $GEN cloud --shape sphere --points "$OOC_POINTS" --noise 0.05 --order "$order" -o "$las"
    out="$WORK/out-$order"
    /usr/bin/time -v $XSECT run "$las" -o "$out" --thickness 0.1 --memory "$MEMORY" \
      --threads "$THREADS" --progress never --force 2> "$WORK/time-$order.txt" || { cat "$WORK/time-$order.txt"; exit 1; }
    grep -E "^xsect:" "$WORK/time-$order.txt" || true
    grep -E "Maximum resident|Elapsed" "$WORK/time-$order.txt" || true
    python3 - "$out/summary.json" "$order" "$MEMORY" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
mib = lambda b: b / 1048576
print(f"{sys.argv[2]}: points {s['points']}, input {sys.argv[2]}, budget {mib(s['memory_budget_bytes']):.0f} MiB, "
      f"peak RSS (VmHWM) {mib(s['peak_rss_bytes']):.0f} MiB, peak anonymous {mib(s['peak_anon_rss_bytes']):.0f} MiB, "
      f"spilled {mib(s['spilled_bytes']):.0f} MiB, wall {s['wall_seconds']:.1f} s, {s['points_per_second']/1e6:.2f} Mpts/s")
PY
    [ -n "${KEEP:-}" ] || rm -f "$las"
  done
fi
