#!/usr/bin/env bash
# The farm test, under a real Slurm cluster on this machine. Run by .ci/run; by hand:
#
#   cargo build --release && bash farm/test/slurm-farm-test.sh
#
# It starts a single-node cluster (installing Slurm from Debian if needed), submits a
# 4-task array job rendering 16 frames, and checks that: all 16 EXRs are complete and
# byte-identical to the same frames rendered by one local process; the statistics hold
# exactly 16 records; resubmitting renders nothing new; a task cancelled with scancel while
# rendering leaves no temporary file and its frame is rendered by the next submission.
# The cluster is stopped on every exit path. If Slurm cannot start, the test fails.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
gemfire="$root/target/release/gemfire"
[ -x "$gemfire" ] || { echo "FAIL: build first: cargo build --release" >&2; exit 1; }
work=$(mktemp -d /tmp/gemfire-slurm.XXXXXX)
passed=0
failed=0
cleanup() {
    bash "$root/farm/slurm/cluster.sh" stop "$work/cluster" 2>/dev/null || true
    rm -rf "$work"
    echo "farm: $passed passed, $failed failed"
}
trap cleanup EXIT
check() {
    if eval "$2"; then
        echo "ok: $1"; passed=$((passed + 1))
    else
        echo "FAILED: $1"; failed=$((failed + 1))
    fi
}

if ! bash "$root/farm/slurm/cluster.sh" start "$work/cluster"; then
    echo "FAILED: Slurm did not start"
    failed=$((failed + 1))
    exit 1
fi
export SLURM_CONF="$work/cluster/slurm.conf"
export GEMFIRE="$gemfire"
cd "$work"

cat >small.ron <<'RON'
(
    name: "farm",
    frames: 16,
    output: (resolution: (64, 48)),
    tracer: (spp: 2),
    camera: (position: (0.0, 2.6, 1.75), target: (0.0, -0.05, 0.0), fov_deg: 22.0),
    lights: [
        (shape: Disk(radius: 1.6), emission: (spectrum: D65, strength: Radiance(1.0)),
         transform: (translation: (0, 3, 0)), target: (0, 0, 0)),
        (shape: Rect(width: 0.25, height: 0.25), emission: (spectrum: D65, strength: Radiance(60.0)),
         transform: (translation: (2.0, 1.7, 1.0)), target: (0, 0, 0)),
    ],
    gems: [(shape: Brilliant(), material: Dielectric(index: Preset("diamond")),
            animation: [Turntable()])],
)
RON
# Frames slow enough (several seconds each) to cancel one mid-render.
sed -e 's/resolution: (64, 48)/resolution: (320, 240)/' -e 's/spp: 2/spp: 48/' small.ron >slow.ron

# The reference: one local process.
"$gemfire" render small.ron --out ref 2>/dev/null

# 1. A 4-task array job.
timeout 300 sbatch --wait --array=0-3 --chdir="$work" --output="$work/first-%a.log" \
    "$root/farm/slurm/render.sbatch" small.ron --out farm >/dev/null
check "16 frames rendered by the array job" '[ "$(ls farm/*.exr | wc -l)" -eq 16 ]'
identical=1
for f in ref/*.exr; do cmp -s "$f" "farm/$(basename "$f")" || { echo "differs: $f"; identical=0; }; done
check "every frame byte-identical to the local render" '[ $identical -eq 1 ]'
check "every frame complete (opens and reads)" \
    'for f in farm/*.exr; do "$gemfire" preview "$f" -o "$f.png" || exit 1; done'
check "exactly 16 statistics records, one per frame" \
    '[ "$(wc -l <farm/farm.stats.jsonl)" -eq 16 ] && [ "$(grep -o "\"frame\":[0-9]*" farm/farm.stats.jsonl | sort -u | wc -l)" -eq 16 ]'
# Log lines start with a UTC timestamp: "2026-12-14T01:02:03Z frame 7 (1/4): …".
check "each task rendered its shard" '[ "$(cat first-*.log | grep -cE "Z frame [0-9]+ \(")" -eq 16 ]'

# 2. Resubmitting renders nothing new.
before=$(stat -c %Y.%s farm/*.exr | md5sum)
timeout 300 sbatch --wait --array=0-3 --chdir="$work" --output="$work/second-%a.log" \
    "$root/farm/slurm/render.sbatch" small.ron --out farm >/dev/null
check "resubmission skips all 16 frames" '[ "$(cat second-*.log | grep -c "Z skip frame")" -eq 16 ]'
check "resubmission renders nothing" '[ "$(cat second-*.log | grep -cE "Z frame [0-9]+ \(")" -eq 0 ]'
check "frames untouched by the resubmission" '[ "$(stat -c %Y.%s farm/*.exr | md5sum)" = "$before" ]'
check "still 16 statistics records" '[ "$(wc -l <farm/farm.stats.jsonl)" -eq 16 ]'

# 3. scancel while rendering.
job=$(sbatch --parsable --array=0 --chdir="$work" --output="$work/cancel-%a.log" \
    "$root/farm/slurm/render.sbatch" slow.ron --out slow --frames 0-1)
job=${job%%;*}
for _ in $(seq 600); do
    grep -q "start frame" cancel-0.log 2>/dev/null && break
    sleep 0.1
done
sleep 2
scancel "$job"
for _ in $(seq 300); do
    [ -z "$(timeout 5 squeue -h -j "$job" 2>/dev/null)" ] && break
    sleep 0.2
done
check "the cancelled task is gone" '[ -z "$(timeout 5 squeue -h -j "$job" 2>/dev/null)" ]'
check "the cancelled task left no temporary file" '[ "$(ls -A slow | grep -c "\.tmp$" || true)" -eq 0 ]'
check "the cancelled frame was not written" '[ ! -e slow/farm.0000.exr ]'
check "the task saw SIGTERM and said so" 'grep -q "interrupted by signal 15" cancel-0.log'
timeout 300 sbatch --wait --array=0 --chdir="$work" --output="$work/after-%a.log" \
    "$root/farm/slurm/render.sbatch" slow.ron --out slow --frames 0-1 >/dev/null
check "the next submission renders the cancelled frame" \
    '[ -s slow/farm.0000.exr ] && "$gemfire" preview slow/farm.0000.exr -o slow/f0.png'
check "and leaves no temporary file" '[ "$(ls -A slow | grep -c "\.tmp$" || true)" -eq 0 ]'

[ "$failed" -eq 0 ]
