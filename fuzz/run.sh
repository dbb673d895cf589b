#!/usr/bin/env bash
# Runs every fuzz target for SECONDS each (default 600), one after the other, one libFuzzer
# process per target (plain libFuzzer, no -jobs: that forks workers logging to ./fuzz-N.log),
# and prints executions and findings. Installs cargo-fuzz if missing.
#
#   fuzz/run.sh [SECONDS] [TARGET...]      e.g. fuzz/run.sh 600   or   fuzz/run.sh 60 scene
#
# Environment: FUZZ_TARGET_DIR (build dir; default $CARGO_TARGET_DIR, else fuzz/target),
# FUZZ_ARGS (extra libFuzzer flags, e.g. "-max_len=4096").
#
# Works on the stable toolchain: cargo-fuzz passes nightly-only flags, which RUSTC_BOOTSTRAP=1
# lets stable rustc accept. We build with `-s none` (no AddressSanitizer: the code under test is
# safe Rust, and a panic is what we look for) and `-a` (debug assertions and overflow checks on,
# so an arithmetic overflow is a finding too).
#
# New inputs go to fuzz/corpus-grown/<target>/ (git-ignored); the committed seeds in
# fuzz/corpus/<target>/ are read but never written. A crash input lands in
# fuzz/artifacts/<target>/ and makes this script exit 1 (2 if an install or build fails).
set -uo pipefail
cd "$(dirname "$0")"

SECONDS_EACH=${1:-600}
shift || true
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(stream_decoder frame_file scene lh1_decode libsurvive stations_file hits_csv)

export RUSTC_BOOTSTRAP=1
export CARGO_TERM_COLOR=never
TARGET_DIR=${FUZZ_TARGET_DIR:-${CARGO_TARGET_DIR:-$PWD/target}}
BUILD_FLAGS=(-s none -a --target-dir "$TARGET_DIR")
read -r -a EXTRA <<<"${FUZZ_ARGS:-}"

if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "installing cargo-fuzz (from crates.io; about 2 minutes on 2 cores)"
  cargo install cargo-fuzz --locked --version "^0.13" || exit 2
fi

mkdir -p logs
for t in "${TARGETS[@]}"; do
  echo "building $t"
  cargo fuzz build "${BUILD_FLAGS[@]}" "$t" >"logs/build-$t.log" 2>&1 \
    || { tail -n 30 "logs/build-$t.log"; echo "build of $t failed"; exit 2; }
done

status=0
printf '%-16s %8s %14s  %s\n' target seconds executions finding
for t in "${TARGETS[@]}"; do
  mkdir -p "corpus-grown/$t" "corpus/$t"
  log="logs/$t.log"
  start=$(date +%s)
  cargo fuzz run "${BUILD_FLAGS[@]}" "$t" "corpus-grown/$t" "corpus/$t" -- \
    -max_total_time="$SECONDS_EACH" -print_final_stats=1 "${EXTRA[@]}" >"$log" 2>&1
  rc=$?
  # libFuzzer's own figures; wall-clock seconds as a fall-back (a crash ends the run early).
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -n 1)
  secs=$(grep -o '^Done [0-9]* runs in [0-9]* second' "$log" | awk '{print $5}' | tail -n 1)
  [ -n "$secs" ] || secs=$(( $(date +%s) - start ))
  if [ $rc -eq 0 ]; then
    finding=none
  else
    status=1
    art=$(grep -o 'artifacts/[^ ]*' "$log" | tail -n 1)
    panic=$(grep -m1 -A1 "panicked at" "$log" | tr '\n' ' ')
    [ -n "$panic" ] || panic=$(grep -m1 -o '==[0-9]*== ERROR: libFuzzer: .*' "$log")
    finding="CRASH rc=$rc ${art:-see fuzz/$log} ${panic}"
  fi
  printf '%-16s %8s %14s  %s\n' "$t" "$secs" "${execs:-?}" "$finding"
done
exit $status
