#!/usr/bin/env bash
# Coverage-guided fuzzing of gemfire's readers with AFL++ (the `afl` crate, stable Rust).
#
#   scripts/fuzz.sh TARGET SECONDS     TARGET: sequence | asc | obj | exr | stats
#
# Needs `cargo install cargo-afl` and, once per toolchain, `cargo afl config --build`.
# Builds fuzz/ (its own workspace, outside the main crate's build) with AFL's
# instrumentation, seeds the corpus from the shipped files (sequences/, their designs,
# tests/data/, tests/hostile/, and frames and statistics rendered here), runs afl-fuzz for
# SECONDS, and prints the executions, the coverage and the crashes. Exits 1 if anything
# crashed or hung: each crash is in fuzz/out/TARGET/default/crashes/ and must become a test
# in tests/hostile/. FUZZ_OUT moves the output folder (default fuzz/out).
set -euo pipefail
cd "$(dirname "$0")/.."
target=${1:?usage: scripts/fuzz.sh TARGET SECONDS}
seconds=${2:?usage: scripts/fuzz.sh TARGET SECONDS}
case "$target" in sequence | asc | obj | exr | stats) ;; *)
    echo "fuzz.sh: unknown target $target (sequence, asc, obj, exr, stats)" >&2
    exit 2
    ;;
esac
root=$PWD
out=${FUZZ_OUT:-$root/fuzz/out}/$target
export CARGO_TARGET_DIR=$root/fuzz/target

(cd fuzz && cargo afl build --release --bin "$target" 2>&1 | tail -n 2)

# Seeds: small files of the target's kind (AFL wants them under 1 MB, and few).
seeds=$(mktemp -d)
trap 'rm -rf "$seeds"' EXIT
case "$target" in
sequence) cp sequences/*.ron tests/hostile/*.ron "$seeds"/ ;;
asc) cp sequences/designs/*.asc tests/data/asc/*.asc tests/hostile/*.asc "$seeds"/ ;;
obj) cp tests/hostile/*.obj "$seeds"/ ;;
exr | stats)
    cargo build --release --quiet --bin gemfire --target-dir "$root/target"
    "$root/target/release/gemfire" render sequences/turntable.ron --frames 0-1 \
        --resolution 16x12 --spp 1 --out "$seeds/run" > /dev/null 2>&1
    if [ "$target" = exr ]; then
        cp "$seeds"/run/*.exr "$seeds"/
    else
        cp "$seeds"/run/*.stats.jsonl "$seeds"/
        printf '{"frame":0}\n' > "$seeds/short.stats.jsonl"
    fi
    rm -rf "$seeds/run"
    ;;
esac
find "$seeds" -type f -size +1M -delete

rm -rf "$out"
mkdir -p "$out"
# No CPU binding (the machine is shared); the readers are fast, so 1 s per run is a hang.
AFL_NO_AFFINITY=1 AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 \
    AFL_NO_UI=1 AFL_QUIET=1 \
    cargo afl fuzz -V "$seconds" -t 1000 -i "$seeds" -o "$out" \
    "$CARGO_TARGET_DIR/release/$target" > "$out/afl.log" 2>&1 || true

# The targets' scratch files (fuzz/src/lib.rs), of processes that are gone.
for f in /dev/shm/gemfire-fuzz-* "${TMPDIR:-/tmp}"/gemfire-fuzz-*; do
    [ -e "$f" ] || continue
    pid=${f##*/gemfire-fuzz-}
    pid=${pid%%-*}
    [ -d "/proc/$pid" ] || rm -rf "$f"
done

stats=$out/default/fuzzer_stats
if [ ! -f "$stats" ]; then
    echo "fuzz.sh: afl-fuzz did not run; its log:" >&2
    tail -n 30 "$out/afl.log" >&2
    exit 2
fi
field() { awk -F' *: *' -v k="$1" '$1 == k { print $2 }' "$stats"; }
crashes=$(find "$out/default/crashes" -type f ! -name README.txt | wc -l)
hangs=$(find "$out/default/hangs" -type f | wc -l)
echo "$target: $(field execs_done) executions in $(field run_time) s, $(field corpus_count) paths, coverage $(field bitmap_cvg), $crashes crashes, $hangs hangs"
if [ "$crashes" -gt 0 ] || [ "$hangs" -gt 0 ]; then
    echo "fuzz.sh: see $out/default/crashes and $out/default/hangs" >&2
    exit 1
fi
