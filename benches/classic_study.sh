#!/usr/bin/env bash
# The 100,000-job classic split-belt study, run for real through the engine.
#
#   benches/classic_study.sh [SLICE_JOBS] [THREADS] [OUT]
#
# Plans a 100 x 1000 grid of learning rate x exploration noise on the
# classic-split protocol (100,000 jobs of 3950 strides), then runs it in
# slices of SLICE_JOBS jobs (`run --max-jobs`, resumable; default: all at
# once) on THREADS threads (default 2) into OUT (default a fresh temporary
# folder, removed at the end), and prints each slice's and the whole
# study's jobs/s and time. Stop it at any slice: running it again with the
# same OUT resumes where it stopped. Peak memory of each step is printed
# when /usr/bin/time is there.
set -euo pipefail
slice="${1:-100000}"
threads="${2:-2}"
out="${3:-}"
here="$(cd "$(dirname "$0")/.." && pwd)"
cargo build --release --quiet --manifest-path "$here/Cargo.toml" --bin gaitsweep
bin="${CARGO_TARGET_DIR:-$here/target}/release/gaitsweep"
work="$(mktemp -d -t gaitsweep-study-XXXXXX)"
trap 'rm -rf "$work"' EXIT
out="${out:-$work/out}"
cat > "$work/study.toml" <<'SPEC'
name = "classic-study"
description = "100,000 classic split-belt jobs: learning rate x exploration noise"
replicates = 1
seed = 2024

[base]
preset = "reference"
protocol = "classic-split"

[grid]
"learner.learning_rate" = { logspace = [1e-5, 1e-4, 100] }
"learner.exploration_std" = { linspace = [1e-4, 4e-4, 1000] }
SPEC
timed() {
    if [ -x /usr/bin/time ]; then
        /usr/bin/time -f "  peak resident %M kB, %e s" "$@"
    else
        "$@"
    fi
}
"$bin" plan "$work/study.toml" --threads "$threads"
start=$(date +%s.%N)
done_jobs=0
while [ ! -f "$out/summary.parquet" ]; do
    t0=$(date +%s.%N)
    said="$(timed "$bin" run "$work/study.toml" --out "$out" --threads "$threads" --max-jobs "$slice" 2>&1)"
    t1=$(date +%s.%N)
    echo "$said" | grep -E "jobs/s|peak resident" || true
    ran=$(echo "$said" | grep -oE "ran [0-9]+" | tail -n 1 | cut -d" " -f2)
    done_jobs=$(( done_jobs + ran ))
    awk -v n="$ran" -v a="$t0" -v b="$t1" -v d="$done_jobs" \
        'BEGIN { printf "slice: %d jobs in %.1f s, %.1f jobs/s (%d of 100000 done)\n", n, b - a, n / (b - a), d }'
done
end=$(date +%s.%N)
awk -v a="$start" -v b="$end" \
    'BEGIN { printf "study: 100000 jobs in %.1f s (%.1f min), %.1f jobs/s\n", b - a, (b - a) / 60, 100000 / (b - a) }'
