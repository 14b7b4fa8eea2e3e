#!/bin/sh
# Regenerates the bundled fixtures byte-for-byte (tests/gen_fixture.rs checks it):
#
#   fixtures/sample.las = xsect-gen cloud --shape plate_holes --points 100000 --format las \
#       --point-format 1 --noise 0.05 --outliers 0 --order shuffled --seed 1 -o fixtures/sample.las
#
# A 100 x 80 x 20 plate with 4 holes r=6 (see `xsect-gen list`), 100k surface
# points, Gaussian noise sigma 0.05, LAS 1.2 point format 1, scale 0.0001
# (2.8 MB). Exact sections: `xsect-gen truth --shape plate_holes --axis z --at 10`.
set -eu
cd "$(dirname "$0")/.."
mkdir -p fixtures
cargo run --release --quiet --bin xsect-gen -- cloud --shape plate_holes --points 100000 \
    --format las --point-format 1 --noise 0.05 --outliers 0 --order shuffled --seed 1 \
    -o fixtures/sample.las
