#!/usr/bin/env bash
# Builds the wheel a package index accepts and checks it: maturin with zig for
# manylinux2014 (glibc 2.17) x86_64, abi3; auditwheel must agree; both licences in the wheel
# and the sdist; installed in a fresh venv it runs `bbmpc --version` and `bbmpc compare`.
# Usage: bash scripts/wheel.sh   (wheel and sdist in target/wheels/)
set -euo pipefail
cd "$(dirname "$0")/.."
TOOLS="${BBMPC_WHEEL_TOOLS:-.venv-wheel}"
[ -x "$TOOLS/bin/python" ] || python3 -m venv "$TOOLS"
"$TOOLS/bin/python" -m pip install -q --upgrade pip "maturin>=1.5,<2" ziglang auditwheel
OUT=target/wheels
rm -rf "$OUT"
# Own target dir: the zig linker would otherwise invalidate the host build's cache.
CARGO_TARGET_DIR=target/manylinux PATH="$TOOLS/bin:$PATH" \
    maturin build --release --zig --compatibility manylinux2014 --out "$OUT" 2>&1 | grep -E "Built|error" || true
PATH="$TOOLS/bin:$PATH" maturin sdist --out "$OUT" 2>&1 | grep -E "Built|error" || true
whl=$(ls "$OUT"/*.whl)
sdist=$(ls "$OUT"/*.tar.gz)
case "$(basename "$whl")" in
    bbmpc-*-cp39-abi3-manylinux*_2_17_x86_64*.whl) echo "wheel: $(basename "$whl")" ;;
    *) echo "FAIL: not an abi3 manylinux_2_17 wheel: $whl"; exit 1 ;;
esac
"$TOOLS/bin/auditwheel" show "$whl" | tee target/auditwheel.txt
# auditwheel wraps its lines: join them before matching.
tr -s ' \n' ' ' < target/auditwheel.txt \
    | grep -q 'consistent with the following platform tag: "manylinux_2_17_x86_64"' \
    || { echo "FAIL: auditwheel does not accept manylinux_2_17_x86_64"; exit 1; }
# Listings first: `grep -q` on a pipe would end the lister early (SIGPIPE under pipefail).
wheel_files=$("$TOOLS/bin/python" -m zipfile -l "$whl")
sdist_files=$(tar tzf "$sdist")
for f in LICENSE-MIT LICENSE-APACHE; do
    grep -q "$f" <<<"$wheel_files" || { echo "FAIL: $f not in the wheel"; exit 1; }
    grep -q "$f" <<<"$sdist_files" || { echo "FAIL: $f not in the sdist"; exit 1; }
done
FRESH=target/wheel-venv
rm -rf "$FRESH"
python3 -m venv "$FRESH"
"$FRESH/bin/python" -m pip install -q "$whl"
# Run from elsewhere so the source tree's python/ cannot be imported instead.
ROOT=$PWD
(cd "$(mktemp -d)" && "$ROOT/$FRESH/bin/bbmpc" --version \
    && "$ROOT/$FRESH/bin/bbmpc" compare --no-plots --quiet > compare.txt && head -9 compare.txt)
echo "wheel OK"
