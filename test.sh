#!/usr/bin/env bash
# Runs every test of gaitsweep. Needs only the Rust toolchain; whatever else
# a test needs it installs here first, or the test fails loudly.
set -euo pipefail
cd "$(dirname "$0")"
cargo fmt --check
cargo clippy --locked --all-targets -- -D warnings
cargo test --locked --all-targets "$@"
