#!/usr/bin/env bash
# Every test on a fresh machine: formatting, lints, all Rust tests, and the
# Python system tests against the real omni-sitl binary.
set -euo pipefail
cd "$(dirname "$0")"
cargo fmt --all -- --check
cargo clippy --all-targets --release -- -D warnings
# Builds target/release/omni-sitl too (firmware-sim has integration tests).
cargo test --workspace --release
test -x target/release/omni-sitl
python=$(scripts/venv.sh)
OMNI_SITL="$PWD/target/release/omni-sitl" "$python" -m pytest tests -q
