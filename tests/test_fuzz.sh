#!/bin/sh
# tests/test_fuzz.sh: the short fuzzing run of make test (issue 13, README "Fuzzing"):
# every libFuzzer target of tests/fuzz/ for FUZZ_TEST_S seconds (default 20),
# via tools/fuzz.sh (one TAP line per target: no crash, no sanitizer report,
# no oracle failure, no input over the 1 s timeout, the slowest input of its
# corpus within the target's stated bound). Needs clang's libFuzzer runtime
# (Debian libclang-rt-14-dev, installed by make deps); without it this is one
# counted skip naming the package.
set -u
BUILD=${BUILD:-build}
FUZZ_TEST_S=${FUZZ_TEST_S:-20}
# a fixed libFuzzer seed, so that make test explores the same inputs first on every
# run (make fuzz draws a new one each time); FUZZ_SEED= (empty) draws one here too
FUZZ_SEED=${FUZZ_SEED-1}
export FUZZ_SEED
FUZZ_CLANG=${FUZZ_CLANG:-clang}
probe=$(mktemp)
trap 'rm -f "$probe"' EXIT
if ! command -v "$FUZZ_CLANG" >/dev/null 2>&1 ||
    ! printf 'int LLVMFuzzerTestOneInput(const char *d, unsigned long n) { return d && n; }\n' |
        "$FUZZ_CLANG" -x c -fsanitize=fuzzer,address,undefined -o "$probe" - >/dev/null 2>&1; then
    echo "ok 1 - fuzz targets not run: clang's libFuzzer runtime is not installed ($FUZZ_CLANG -fsanitize=fuzzer does not link; Debian package libclang-rt-14-dev, make deps installs it) # SKIP"
    echo "1..1"
    exit 0
fi
if ! out=$(nice -n 10 make --no-print-directory fuzz-build BUILD="$BUILD" 2>&1); then
    printf '%s\n' "$out" | tail -n 20 | sed 's/^/# /'
    echo "not ok 1 - the fuzz targets build (make fuzz-build)"
    echo "1..1"
    exit 0
fi
# two halves of the targets at once, one per core (make test's time), then one
# TAP stream numbered in order
half_a="" half_b="" i=0
for f in tests/fuzz/fuzz_*.c; do
    t=$(basename "$f" .c)
    if [ $((i % 2)) -eq 0 ]; then half_a="$half_a $t"; else half_b="$half_b $t"; fi
    i=$((i + 1))
done
ta=$(mktemp) tb=$(mktemp)
trap 'rm -f "$probe" "$ta" "$tb"' EXIT
BUILD=$BUILD FUZZ_S=$FUZZ_TEST_S FUZZ_TAP=1 FUZZ_TARGETS="$half_a" sh tools/fuzz.sh >"$ta" 2>&1 &
pid_a=$!
BUILD=$BUILD FUZZ_S=$FUZZ_TEST_S FUZZ_TAP=1 FUZZ_TARGETS="$half_b" sh tools/fuzz.sh >"$tb" 2>&1
wait "$pid_a"
cat "$ta" "$tb" | grep -vE '^1\.\.[0-9]+$' |
    awk '/^ok [0-9]+ / { $2 = ++n } /^not ok [0-9]+ / { $3 = ++n } { print } END { print "1.." n }'
exit 0
