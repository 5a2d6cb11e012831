#!/usr/bin/env bash
# Short fuzz runs of every target (CI: 20 s each; BBMPC_FUZZ_SECONDS to change): the f64 and
# f32 (C ABI) controllers over every transition mode, the controller configuration property,
# the estimator, the axis plan, the look-ahead and its early-turn check. Corpora live in fuzz/corpus/ (kept in the repository,
# minimised); a crash leaves its input in fuzz/artifacts/ and fails the script.
# cargo-fuzz passes nightly-only flags (-Z...) to rustc; RUSTC_BOOTSTRAP=1 lets the stable
# toolchain accept them (no sanitizer: -s none; the memory-safety checks are valgrind's and
# the no-unsafe core's).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET="${BBMPC_FUZZ_SECONDS:-20}"
CARGO_FUZZ_VERSION=0.13.2
if ! cargo fuzz --version 2>/dev/null | grep -q "$CARGO_FUZZ_VERSION"; then
    cargo install cargo-fuzz --version "$CARGO_FUZZ_VERSION" --locked --quiet
fi
export RUSTC_BOOTSTRAP=1
TARGETS="controller_update controller_f32 controller_config estimator plan_axis passing_speed turn_crossing"
if ! cargo fuzz build --fuzz-dir fuzz -s none --release > /tmp/bbmpc-fuzz-build.log 2>&1; then
    tail -30 /tmp/bbmpc-fuzz-build.log
    echo "FAIL: the fuzz targets do not build"
    exit 1
fi
for t in $TARGETS; do
    mkdir -p "fuzz/corpus/$t"
    log="$(mktemp)"
    if ! cargo fuzz run --fuzz-dir fuzz -s none --release "$t" "fuzz/corpus/$t" -- \
        -max_total_time="$SECONDS_PER_TARGET" -max_len=512 -print_final_stats=1 > "$log" 2>&1; then
        tail -40 "$log"
        echo "FAIL: fuzz target $t found a crash (input in fuzz/artifacts/$t)"
        exit 1
    fi
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$')
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')
    echo "fuzz $t: $runs runs in ${SECONDS_PER_TARGET} s ($((runs / SECONDS_PER_TARGET)) runs/s), $cov edges, corpus $(ls "fuzz/corpus/$t" | wc -l) inputs"
    rm -f "$log"
done
