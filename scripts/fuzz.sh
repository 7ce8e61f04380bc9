#!/usr/bin/env bash
# Fuzz every target in fuzz/ for SECONDS (default 600) each, one after the other, and print a
# Markdown table of executions, coverage and crashes (docs/tools.md's fuzz table is its output).
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]
#
# Needs only the stable toolchain: it passes rustc the same instrumentation flags as cargo-fuzz
# with `--sanitizer none` (SanitizerCoverage inline 8-bit counters, PC table and comparison
# tracing, which libFuzzer reads), plus debug assertions and overflow checks so that an
# arithmetic overflow is a finding. libfuzzer-sys builds libFuzzer itself with the C++ compiler.
# Corpora and findings go under target/fuzz/ (FUZZ_DIR), never into the repository.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-600}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(weights_decode kobuki_finder scip_decoder controller)
fi
work="${FUZZ_DIR:-$PWD/target/fuzz}"
host="$(rustc -vV | sed -n 's/^host: //p')"
mkdir -p "$work"

RUSTFLAGS="--cfg fuzzing -Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares -Cdebug-assertions -Coverflow-checks" \
CARGO_TARGET_DIR="$work/build" \
    cargo build --manifest-path fuzz/Cargo.toml --release --bins --target "$host"

echo "| target | seconds | executions | executions/s | coverage (edges) | features | corpus | crashes |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|"
for t in "${targets[@]}"; do
    corpus="$work/corpus/$t"
    findings="$work/artifacts/$t/"
    log="$work/$t.log"
    mkdir -p "$corpus" "$findings"
    status=0
    "$work/build/$host/release/$t" "$corpus" -max_total_time="$seconds" -print_final_stats=1 \
        -artifact_prefix="$findings" > "$log" 2>&1 || status=$?
    # libFuzzer's final statistics: "stat::number_of_executed_units: N" and the last status
    # line "#N DONE cov: C ft: F corp: K/..." (or "pulse"/"NEW" lines if it stopped early).
    execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
    rate="$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)"
    last="$(grep -E '^#[0-9]+' "$log" | tail -1)"
    cov="$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<< "$last")"
    ft="$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<< "$last")"
    corp="$(sed -n 's/.* corp: \([0-9]*\).*/\1/p' <<< "$last")"
    crashes="$(find "$findings" -type f | wc -l)"
    echo "| $t | $seconds | ${execs:-?} | ${rate:-?} | ${cov:-?} | ${ft:-?} | ${corp:-?} | $crashes |"
    if [ "$status" -ne 0 ]; then
        echo "$t: libFuzzer exited with $status; see $log and $findings" >&2
    fi
done
