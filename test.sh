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
export OMNI_SITL="$PWD/target/release/omni-sitl"
# The system tests mostly wait on the vehicle's clock (their CPU is a fifth
# of their time): two workers, one test file each at a time, so the clients'
# real-time examples fly beside the rest; the tests that measure the host's
# timing (tick overruns under a flood, a stall) run alone afterwards.
"$python" -m pytest tests -q -n 2 --dist loadfile -m "not serial"
"$python" -m pytest tests -q -m serial
