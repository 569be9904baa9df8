#!/usr/bin/env bash
# Runs every test of gaitsweep. Needs only the Rust toolchain; whatever else
# a test needs it installs here first, or the test fails loudly.
#
# The tests run with TMPDIR set to a fresh folder that must be empty when
# they end: every scratch folder they make is a TempDir that removes itself,
# and every process they start is stopped. If anything is left, this script
# lists it and fails. Compiling happens before, with the caller's TMPDIR:
# rustc's own temporary files are not the tests'.
set -euo pipefail
cd "$(dirname "$0")"
cargo fmt --all --check
# --workspace: the Python package's compiled module (python/) too; the
# tests below build and install it themselves (tests/python_package.rs).
cargo clippy --locked --workspace --all-targets -- -D warnings
# The C library's math (README, Determinism) must build too, warnings and
# all: a lint pass of every target with the feature (no second test run,
# whose results would differ from the portable math's pinned bits).
cargo clippy --locked --all-targets --features platform-math -- -D warnings
cargo test --locked --all-targets --no-run "$@"

test_tmp="$(mktemp -d -t gaitsweep-test-tmp.XXXXXXXX)"
check_test_tmp() {
    local status=$?
    if [ -n "$(find "$test_tmp" -mindepth 1 -print -quit)" ]; then
        {
            echo "test.sh: FAILED: the tests left files in their TMPDIR $test_tmp:"
            find "$test_tmp" -mindepth 1 -maxdepth 3 -printf '  %y %8s  %P\n' | sort -k3
            du -sh "$test_tmp" | sed 's/^/  total /'
        } >&2
        [ "$status" -ne 0 ] || status=1
    fi
    rm -rf "$test_tmp"
    exit "$status"
}
trap check_test_tmp EXIT
TMPDIR="$test_tmp" cargo test --locked --all-targets "$@"
