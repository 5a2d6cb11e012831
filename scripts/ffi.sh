#!/usr/bin/env bash
# Firmware path checks: the no_std staticlib builds on its own (no std, no allocator), the
# checked-in C header matches cbindgen's output, and the C example (C99, -Werror) links —
# which it only does if no panic path survived LTO — and flies its maneuver; the C check of
# the ABI's error paths (bad settings, transactional init, stale storage) runs too.
set -euo pipefail
cd "$(dirname "$0")/.."
CBINDGEN_VERSION=0.29.2
if ! cbindgen --version 2>/dev/null | grep -q "$CBINDGEN_VERSION"; then
    cargo install cbindgen --version "$CBINDGEN_VERSION" --locked --quiet
fi
cargo build --release --manifest-path crates/bbmpc-ffi/Cargo.toml
tmp="$(mktemp -d)"
cbindgen --quiet --config crates/bbmpc-ffi/cbindgen.toml --crate bbmpc-ffi \
    --output "$tmp/bbmpc.h" crates/bbmpc-ffi
if ! diff -u crates/bbmpc-ffi/include/bbmpc.h "$tmp/bbmpc.h"; then
    echo "crates/bbmpc-ffi/include/bbmpc.h is stale: regenerate it with" >&2
    echo "  cbindgen --config crates/bbmpc-ffi/cbindgen.toml --crate bbmpc-ffi --output crates/bbmpc-ffi/include/bbmpc.h crates/bbmpc-ffi" >&2
    exit 1
fi
cc -std=c99 -Wall -Wextra -Werror -O2 examples/c/fly.c -Icrates/bbmpc-ffi/include \
    crates/bbmpc-ffi/target/release/libbbmpc_ffi.a -lm -o "$tmp/fly"
cc -std=c99 -Wall -Wextra -Werror -O2 examples/c/abi_errors.c -Icrates/bbmpc-ffi/include \
    crates/bbmpc-ffi/target/release/libbbmpc_ffi.a -lm -o "$tmp/abi_errors"
"$tmp/abi_errors"
"$tmp/fly"
cc -std=c99 -Wall -Wextra -Werror -O2 examples/c/abi_errors.c -Icrates/bbmpc-ffi/include \
    crates/bbmpc-ffi/target/release/libbbmpc_ffi.a -lm -o "$tmp/abi_errors"
"$tmp/abi_errors"
