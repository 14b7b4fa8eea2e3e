#!/bin/sh
# Measures xsect-gen write throughput and peak memory (not a test):
#   tools/bench-gen.sh [OUTDIR]        (default: a temp dir, removed at the end)
# Prints one line per case: points, format, order, wall s, CPU s (user+sys),
# Mpts/s by wall and by CPU time, peak RSS (KiB, from /usr/bin/time).
# CPU-time rates are the single-core figure on a loaded machine.
set -eu
cd "$(dirname "$0")/.."
cargo build --release --quiet --bin xsect-gen
BIN=target/release/xsect-gen
OUT=${1:-$(mktemp -d)}
mkdir -p "$OUT"
printf '%-10s %-6s %-9s %8s %8s %10s %10s %10s\n' points format order wall_s cpu_s Mpts/s_wall Mpts/s_cpu peak_KiB
run() { # points format order extra...
    n=$1; f=$2; o=$3; shift 3
    /usr/bin/time -f '%e %U %S %M' -o "$OUT/time.txt" \
        "$BIN" cloud --shape plate_holes --points "$n" --format "$f" --order "$o" \
        --noise 0.05 --outliers 0.001 --seed 1 --quiet -o "$OUT/bench.$f" "$@"
    read -r wall user sys rss < "$OUT/time.txt"
    awk -v n="$n" -v f="$f" -v o="$o" -v w="$wall" -v u="$user" -v s="$sys" -v r="$rss" \
        'BEGIN { c = u + s; printf "%-10d %-6s %-9s %8.2f %8.2f %10.1f %10.1f %10d\n", n, f, o, w, c, n / w / 1e6, n / (c > 0 ? c : 1e-9) / 1e6, r }'
    rm -f "$OUT/bench.$f"
}
for n in 1000000 50000000; do
    run $n las shuffled --point-format 1
    run $n las sorted-z --point-format 1
done
run 50000000 las shuffled --point-format 6
run 50000000 las tiles --point-format 1
run 50000000 ply shuffled --ply-type float32
run 10000000 laz shuffled --point-format 1
run 10000000 xyz shuffled
[ $# -ge 1 ] || rm -rf "$OUT"
