#!/bin/sh
# Measures xsect-gen write throughput and peak memory (not a test):
#   tools/bench-gen.sh [OUTDIR]        (default: a temp dir, removed at the end)
# Prints one line per case: points, format, order, destination (a file, or
# /dev/null to isolate generation + encoding), wall/user/sys seconds, Mpts/s
# by wall and by user time, peak RSS (KiB, from /usr/bin/time). On a shared
# machine the user-time rate is the single-core figure; sys is the kernel's
# page-cache copy of the written bytes.
set -eu
cd "$(dirname "$0")/.."
cargo build --release --quiet --bin xsect-gen
BIN=target/release/xsect-gen
OUT=${1:-$(mktemp -d)}
mkdir -p "$OUT"
printf '%-10s %-6s %-9s %-5s %7s %7s %7s %11s %11s %9s\n' points format order dest wall_s user_s sys_s Mpts/s_wall Mpts/s_user peak_KiB
run() { # points format order dest(file|null) extra...
    n=$1; f=$2; o=$3; d=$4; shift 4
    if [ "$d" = null ]; then out=/dev/null; else out="$OUT/bench.$f"; fi
    /usr/bin/time -f '%e %U %S %M' -o "$OUT/time.txt" \
        "$BIN" cloud --shape plate_holes --points "$n" --format "$f" --order "$o" \
        --noise 0.05 --outliers 0.001 --seed 1 --quiet -o "$out" "$@"
    read -r wall user sys rss < "$OUT/time.txt"
    awk -v n="$n" -v f="$f" -v o="$o" -v d="$d" -v w="$wall" -v u="$user" -v s="$sys" -v r="$rss" \
        'BEGIN { printf "%-10d %-6s %-9s %-5s %7.2f %7.2f %7.2f %11.1f %11.1f %9d\n", n, f, o, d, w, u, s, n / w / 1e6, n / (u > 0 ? u : 1e-9) / 1e6, r }'
    rm -f "$OUT/bench.$f"
}
for n in 1000000 50000000; do
    run $n las shuffled file --point-format 1
    run $n las sorted-z file --point-format 1
done
run 50000000 las shuffled null --point-format 1
run 50000000 las sorted-z null --point-format 1
run 50000000 las shuffled file --point-format 6
run 50000000 las tiles file --point-format 1
run 50000000 ply shuffled file --ply-type float32
run 10000000 laz shuffled file --point-format 1
run 10000000 xyz shuffled file
run 100000000 las shuffled file --point-format 1
[ $# -ge 1 ] || rm -rf "$OUT"
