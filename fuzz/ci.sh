#!/usr/bin/env bash
# Fuzzes every target for a fixed time (`.ci/run` calls this; it runs the
# same locally). Fails when any target finds a crash, a panic, a hang
# (-timeout) or an oversized allocation (-rss_limit_mb / malloc limit), and
# prints the reproducer.
#
#   fuzz/ci.sh [SECONDS_PER_TARGET]       (default $XSECT_FUZZ_SECONDS or 15)
#
# Needs a nightly toolchain (installed if missing) and cargo-fuzz (installed
# with `cargo install cargo-fuzz --locked` if missing). The build goes to
# $XSECT_FUZZ_TARGET_DIR (default ~/.cache/xsect-ci/fuzz-target, outside the
# clone, so a second CI run only rebuilds xsect). Inputs the fuzzer finds go
# to a scratch corpus; the committed seeds in fuzz/corpus/TARGET are only
# read. A failing input is copied to fuzz/artifacts/TARGET/ (git-ignored).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")"
fuzz_dir=$PWD
secs="${1:-${XSECT_FUZZ_SECONDS:-15}}"
target_dir="${XSECT_FUZZ_TARGET_DIR:-$HOME/.cache/xsect-ci/fuzz-target}"

if ! rustup toolchain list | grep -q '^nightly'; then
  rustup toolchain install nightly --profile minimal
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
  cargo install cargo-fuzz --locked
fi
# every [[bin]] of fuzz/Cargo.toml
mapfile -t targets < <(cargo +nightly fuzz list)
[ "${#targets[@]}" -gt 0 ] || { echo "fuzz: \`cargo fuzz list\` found no targets"; exit 1; }

t0=$(date +%s)
cargo +nightly fuzz build -O --target-dir "$target_dir" >/dev/null
echo "fuzz: targets built in $(( $(date +%s) - t0 ))s"

# on tmpfs when there is one: the curves target's writers sync their files
scratch_base=/dev/shm
[ -d "$scratch_base" ] && [ -w "$scratch_base" ] || scratch_base="${TMPDIR:-/tmp}"
work=$(mktemp -d "$scratch_base/xsect-fuzz.XXXXXX")
trap 'rm -rf "$work"' EXIT
export XSECT_FUZZ_SCRATCH="$work/scratch"
for t in "${targets[@]}"; do mkdir -p "$work/corpus/$t" "$work/artifacts/$t"; done

# Journal and curves.jsonl seeds in this build's own format, when the tests
# built the binary (the committed seeds may predate a format change).
xsect_bin=""
for b in ../target/release-tests/xsect "${CARGO_TARGET_DIR:-../target}/release-tests/xsect"; do
  [ -x "$b" ] && xsect_bin=$b && break
done
if [ -n "$xsect_bin" ] && "$xsect_bin" run ../fixtures/sample.las -o "$work/seedrun" --force \
    --formats jsonl,dxf,step,iges,svg,html --progress never --quiet >/dev/null 2>&1; then
  cp "$work/seedrun/.xsect/journal.bin" "$work/corpus/journal/fresh-sample.bin"
  head -n 2 "$work/seedrun/curves.jsonl" > "$work/corpus/curves/fresh-sample.jsonl"
  # the files that journal refers to beside it (read only)
  export XSECT_FUZZ_JOURNAL_DIR="$work/seedrun/.xsect"
fi

failed=()
for t in "${targets[@]}"; do
  log="$work/$t.log"
  rc=0
  # a LAZ input decodes its points through the instrumented `laz` crate,
  # about 150x slower than a release build (a 33 KB input: 4-7 s here, 0.04 s
  # released), so its per-input limit is longer; a hang is still caught
  timeout=10
  [ "$t" = laz ] && timeout=60
  cargo +nightly fuzz run -O --target-dir "$target_dir" "$t" "$work/corpus/$t" "corpus/$t" -- \
    -max_total_time="$secs" -timeout="$timeout" -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$work/artifacts/$t/" >"$log" 2>&1 || rc=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  # (no final stats after a crash: the last status line's count)
  [ -n "$execs" ] || execs=$(sed -n 's/^#\([0-9]*\).*/\1/p' "$log" | tail -1)
  echo "fuzz: $t: ${execs:-?} executions in ${secs}s, exit $rc"
  if [ "$rc" -ne 0 ]; then
    failed+=("$t")
    echo "---- fuzz: $t failed; the end of its log:"
    tail -n 60 "$log"
    mkdir -p "artifacts/$t"
    for a in "$work/artifacts/$t"/*; do
      [ -e "$a" ] || continue
      cp "$a" "artifacts/$t/"
      echo "---- reproducer: $fuzz_dir/artifacts/$t/$(basename "$a") ($(wc -c <"$a") bytes); replay with"
      echo "     (cd $fuzz_dir && cargo +nightly fuzz run -O $t artifacts/$t/$(basename "$a"))"
      echo "     base64: $(head -c 4096 "$a" | base64 -w0)"
    done
  fi
done
if [ "${#failed[@]}" -gt 0 ]; then
  echo "fuzz: FAILED: ${failed[*]}"
  exit 1
fi
echo "fuzz: ${#targets[@]} targets, no crash or hang (total $(( $(date +%s) - t0 ))s)"
