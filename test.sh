#!/usr/bin/env bash
# Every test on a fresh machine: formatting, lints, all Rust tests, and the
# Python system tests against the real omni-sitl binary.
set -euo pipefail
cd "$(dirname "$0")"
cargo fmt --all -- --check
# The Python packages install while Rust builds (measured: it saves
# little, pip takes CPU too, but it waits on the network beside the build).
venv_log=$(mktemp)
scripts/venv.sh >"$venv_log" 2>&1 &
venv_pid=$!
cargo clippy --all-targets --release -- -D warnings
# Builds target/release/omni-sitl too (firmware-sim has integration tests).
# Examples are left to clippy's check above: building them for real took
# a tenth of the build, and they are tools, not tests.
cargo test --workspace --release --lib --bins --tests
cargo test --workspace --release --doc
test -x target/release/omni-sitl
if ! wait "$venv_pid"; then
  cat "$venv_log" >&2
  echo "test.sh: setting up .venv failed" >&2
  exit 1
fi
python=$(tail -n 1 "$venv_log")
rm -f "$venv_log"
export OMNI_SITL="$PWD/target/release/omni-sitl"
# The system tests mostly wait on the vehicle's clock (their CPU is a fifth
# of their time): two workers, one test file each at a time, so the clients'
# real-time examples fly beside the rest; the tests that measure the host's
# timing (tick overruns under a flood, a stall) run alone afterwards.
"$python" -m pytest tests -q -n 2 --dist loadfile -m "not serial"
"$python" -m pytest tests -q -m serial
