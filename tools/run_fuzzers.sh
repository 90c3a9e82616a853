#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz/ (the input readers, the config reader, the checkpoint
# reader) in build-fuzz/ (clang++ with ASan + UBSan) and runs
# each for a fixed budget, starting from the seed corpus tests/fuzz/corpus/<reader>/ (new inputs
# go to build-fuzz/corpus/<reader>/, the repository copy is read only).
# Needs: clang-14 (clang++), libclang-rt-14-dev (libFuzzer + sanitizer runtimes), cmake, make.
#   tools/run_fuzzers.sh            # 10 s per target
#   FUZZ_SECONDS=60 tools/run_fuzzers.sh fuzz_pcd fuzz_ply
# Exit status is non-zero if any target crashes, leaks, hangs (> 5 s on one input) or fails
# to build; the crashing input is left in build-fuzz/artifacts/.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${FUZZ_BUILD_DIR:-build-fuzz}
SECONDS_EACH=${FUZZ_SECONDS:-10}
CXX_BIN=${FUZZ_CXX:-$(command -v clang++-14 || command -v clang++ || true)}
C_BIN=${FUZZ_CC:-$(command -v clang-14 || command -v clang || true)}
if [ -z "$CXX_BIN" ] || [ -z "$C_BIN" ]; then
    echo "run_fuzzers: clang++ not found (apt-get install clang-14 libclang-rt-14-dev)" >&2
    exit 2
fi
ALL_TARGETS="fuzz_points_bin fuzz_nuscenes_bin fuzz_pcd fuzz_ply fuzz_kitti_label fuzz_kitti_calib fuzz_image_set
             fuzz_config fuzz_checkpoint"
TARGETS=${*:-$ALL_TARGETS}

cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$CXX_BIN" \
      -DCMAKE_C_COMPILER="$C_BIN" -DLSF_FUZZ=ON -DLSF_BUILD_TESTS=OFF -DLSF_BUILD_APPS=OFF \
      -DLSF_WITH_ONEDNN=OFF -DLSF_WITH_OPENMP=OFF >/dev/null
# shellcheck disable=SC2086
cmake --build "$BUILD" -j "${FUZZ_JOBS:-2}" --target $TARGETS

mkdir -p "$BUILD/artifacts"
failed=""
for t in $TARGETS; do
    reader=${t#fuzz_}
    seeds=tests/fuzz/corpus/$reader
    work=$BUILD/corpus/$reader
    mkdir -p "$work"
    echo "== $t: ${SECONDS_EACH}s from $seeds"
    if ! "$BUILD/bin/$t" -max_total_time="$SECONDS_EACH" -timeout=5 -rss_limit_mb=2048 -max_len=65536 \
            -print_final_stats=1 -artifact_prefix="$BUILD/artifacts/$t-" "$work" "$seeds" \
            > "$BUILD/$t.log" 2>&1; then
        echo "   FAILED (log: $BUILD/$t.log)"; tail -n 30 "$BUILD/$t.log"; failed="$failed $t"
    else
        grep -E "stat::number_of_executed_units|stat::peak_rss_mb" "$BUILD/$t.log" | tr '\n' ' '; echo
    fi
done
if [ -n "$failed" ]; then
    echo "run_fuzzers: failures:$failed" >&2
    exit 1
fi
echo "run_fuzzers: all targets ran ${SECONDS_EACH}s without a failure"
