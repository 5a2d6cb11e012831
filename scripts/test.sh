#!/usr/bin/env bash
# Sets up everything and runs every test: Rust (fmt, clippy, tests, no_std build) and Python
# (ruff, pytest through the installed wheel). Usage: bash scripts/test.sh
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/_venv.sh "[test]"

echo "== cargo fmt";     cargo fmt --all -- --check
echo "== cargo clippy";  cargo clippy --workspace --all-targets -- -D warnings
echo "== cargo test";    cargo test --workspace
echo "== no_std core";   cargo build -p bbmpc-core --no-default-features
echo "== no_std tests";  cargo test -p bbmpc-core --no-default-features --release --lib --tests
echo "== ffi fmt/clippy"; (cd crates/bbmpc-ffi && cargo fmt -- --check && cargo clippy --release -- -D warnings)
echo "== ffi + C";       bash scripts/ffi.sh
echo "== Cortex-M4F";    bash scripts/mcu.sh
echo "== fuzz";          bash scripts/fuzz.sh
echo "== ruff";          ruff check python tests benches && ruff format --check python tests benches
echo "== mypy";          python -m mypy python/bbmpc
echo "== stubtest";      python -m mypy.stubtest bbmpc._bbmpc
echo "== pytest";        python -m pytest -q
echo "== wheel";         bash scripts/wheel.sh
