#!/usr/bin/env bash
# Where a Cortex-M4F tick's instructions go: flies one flight of examples/mcu alone
# (FLIGHT=1 adaptive, the default; 0 compensated) in QEMU with its log of executed
# translation blocks (-d exec,nochain,in_asm), sums each block's instruction count per
# function and prints the functions by instructions per update (the flight's 3,072 updates;
# the harness's own plant is `flight_run`), each with how often it is entered per update
# (calls, and loops that branch back to its first instruction).
# Inlined code counts in its caller. Needs the library that `bash scripts/mcu.sh` builds.
# Usage: bash scripts/mcu_profile.sh [FLIGHT] [ROWS]
set -euo pipefail
cd "$(dirname "$0")/.."
flight="${1:-1}"
rows="${2:-25}"
out=target/mcu
[ -e "$out/libbbmpc_m4f.a" ] || { echo "mcu_profile: run bash scripts/mcu.sh first" >&2; exit 1; }
common=(-std=c99 -O2 -ffp-contract=off -Wall -Wextra -Werror -Icrates/bbmpc-ffi/include)
arm-none-eabi-gcc "${common[@]}" -DMCU_PROFILE_FLIGHT="$flight" -mcpu=cortex-m4 -mthumb \
    -mfloat-abi=hard -mfpu=fpv4-sp-d16 -ffunction-sections -fdata-sections examples/mcu/mcu.c \
    examples/mcu/flight.c "$out/libbbmpc_m4f.a" -T examples/mcu/mps2-an386.ld -nostartfiles \
    --specs=rdimon.specs -Wl,--gc-sections -Wl,--no-warn-execstack -lm -o "$out/profile.elf"
log="$out/profile.log"
timeout 600 qemu-system-arm -M mps2-an386 -nographic -monitor none -serial none \
    -icount shift=7 -semihosting-config enable=on,target=native -kernel "$out/profile.elf" \
    -d exec,nochain,in_asm -D "$log" > /dev/null
arm-none-eabi-nm "$out/profile.elf" > "$out/profile.nm"
python3 - "$log" "$rows" "$flight" "$out/profile.nm" <<'PY'
import collections, re, sys
path, rows, flight, nm = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
entry = {}  # function address -> name: a block starting there is a call (or a loop back)
for line in open(nm):
    parts = line.split()
    if len(parts) == 3 and parts[1] in "tT":
        entry[int(parts[0], 16) & ~1] = parts[2]
calls = collections.Counter()
UPDATES = 3072
CRATES = {"bbmpc_core", "bbmpc_ffi", "core", "compiler_builtins"}
size, cost = {}, collections.Counter()
block_pc, count = None, 0
with open(path, errors="replace") as f:
    for line in f:
        if line.startswith("Trace"):
            pc = int(line.split("[")[1].split("/")[1], 16)
            name = line.rsplit("]", 1)[1].strip()
            cost[name] += size.get(pc, 1)
            if pc in entry:
                calls[name] += 1
        elif line.startswith("IN:"):
            block_pc, count = None, 0
        elif line.startswith("0x"):
            if block_pc is None:
                block_pc = int(line.split(":")[0], 16)
            count += 1
        elif not line.strip() and block_pc is not None:
            size[block_pc] = count  # the latest translation of the block at this address
            block_pc = None


def readable(name: str) -> str:
    """The identifiers of a Rust v0 symbol, crate names and disambiguators dropped."""
    if not name.startswith("_R"):
        return name
    idents, i = [], 2
    while i < len(name):
        ch = name[i]
        if ch.isdigit():  # <length>[_]<identifier>
            m = re.match(r"(\d+)_?", name[i:])
            n, start = int(m.group(1)), i + m.end()
            if name[start:start + n] not in CRATES and n > 0:
                idents.append(name[start:start + n])
            i = start + n
        elif ch in "sB":  # a disambiguator or a back-reference: base-62 digits, then _
            i = name.find("_", i) + 1 or len(name)
        else:  # a tag (N, M, C, I, E, a type such as f)
            i += 1
    return "::".join(dict.fromkeys(idents)) or name


total = sum(cost.values())
print(f"mcu_profile: {'adaptive' if flight == '1' else 'compensated'} flight, "
      f"{total / UPDATES:.0f} instructions per update in all (the harness's plant included)")
print("instructions per update, entries per update, function")
for name, n in cost.most_common(rows):
    print(f"{n / UPDATES:8.0f} {calls[name] / UPDATES:6.2f}  {readable(name)}")
PY
rm -f "$log" "$out/profile.nm"
