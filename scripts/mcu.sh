#!/usr/bin/env bash
# Firmware on a real microcontroller target: builds the C ABI staticlib for the Cortex-M4F
# (thumbv7em-none-eabihf, core built from source with Debian's rustc-web and -Zbuild-std),
# links the bare-metal flight in examples/mcu (own vector table, linker script for QEMU's
# mps2-an386, semihosting output), runs it in QEMU with instruction counting, and checks
# that its commands are bit-identical to the same flights built for this host (a compensated
# and an adaptive waypoint flight, and a race through six gates with the look-ahead). Prints
# instructions per update and per racing tick (mean / max), flash of the library part, RAM
# and stack; fails on any mismatch or when a budget is exceeded. Usage: bash scripts/mcu.sh
set -euo pipefail
cd "$(dirname "$0")/.."

# Budgets (issue 13): f32 update with compensation on, M4F instructions; library flash; stack
# (of both the compensated and the adaptive update, issue 24).
# Flash raised from 40 to 48 KiB for the coupled tilt model (issue 23: the shared-flip losses
# compiled at three rate shares, the synchronised non-critical profile, the braking reserve;
# 48.4 KB measured); the racing issue allows up to 64 KiB for the whole feature set. The mean
# raised from 4,000 to 4,500: this flight's compensated mean went 3,984 -> 4,289 with the
# along-the-move arrival margin (its diagonal moves now stop on the target, which costs the
# braking searches more iterations), while the host's forward-sideways replay got cheaper
# (callgrind, f32: 3,660 -> 3,260 instructions per update).
# Flash raised from 48 to 56 KiB for the look-ahead (issue 25: bbmpc_controller_passing_speed
# in the firmware, 52.8 KB measured with it, 49.1 KB without). A racing tick (the look-ahead
# and the update) has a guard, not a goal: its passing-speed search is ~150k instructions.
MAX_MEAN_INSTRUCTIONS=4500
MAX_WORST_INSTRUCTIONS=8000
MAX_LIBRARY_FLASH=57344
MAX_STACK=1024
MAX_RACING_INSTRUCTIONS=200000
# The adaptive update (estimation on, coupled loop): issue 24's budget, 5,000 mean / 9,000 max
# (4,982 / 8,458 measured when it was met: the f32 kernels, the estimator's out-of-place step
# and the braking search's warm Newton steps).
MAX_ADAPTIVE_MEAN_INSTRUCTIONS=5000
MAX_ADAPTIVE_WORST_INSTRUCTIONS=9000

need=()
command -v arm-none-eabi-gcc >/dev/null || need+=(gcc-arm-none-eabi libnewlib-arm-none-eabi)
[ -e /usr/lib/arm-none-eabi/lib/thumb/v7e-m+fp/hard/librdimon.a ] || need+=(libnewlib-arm-none-eabi)
command -v qemu-system-arm >/dev/null || need+=(qemu-system-arm)
[ -x /usr/bin/rustc ] && /usr/bin/rustc --version | grep -q '^rustc 1\.9[6-9]' || need+=(rustc-web cargo-web)
[ -d /usr/lib/rustlib/src/rust/library/core ] || need+=(rust-web-src)
if [ ${#need[@]} -gt 0 ]; then
    echo "== mcu: installing ${need[*]}"
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}" >/dev/null
fi

out=target/mcu
mkdir -p "$out"
echo "== mcu: staticlib for thumbv7em-none-eabihf (Debian $(/usr/bin/rustc --version | cut -d' ' -f2), -Zbuild-std=core)"
# RUSTC_BOOTSTRAP=1: -Zbuild-std is unstable; this is the stable 1.96 compiler.
RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 /usr/bin/cargo build --quiet --release -Zbuild-std=core \
    --target thumbv7em-none-eabihf --manifest-path crates/bbmpc-ffi/Cargo.toml --target-dir "$out/rust"
rust_lib="$out/rust/thumbv7em-none-eabihf/release/libbbmpc_ffi.a"
# The firmware library: bbmpc and the compiler_builtins it needs, merged into one object whose
# only global symbols are the eight bbmpc_* functions (the look-ahead's among them). Rust's staticlib also carries
# compiler_builtins' memcpy/memset/memmove/strlen and soft-float helpers as (weak) globals,
# which would otherwise replace newlib's or an RTOS's for the whole firmware.
lib_mcu="$out/libbbmpc_m4f.a"
exports=(bbmpc_config_default bbmpc_controller_init bbmpc_controller_update
         bbmpc_controller_update_attitude bbmpc_controller_estimates bbmpc_controller_reset
         bbmpc_controller_passing_speed bbmpc_status_message)
arm-none-eabi-ld -r --whole-archive "$rust_lib" -o "$out/bbmpc_m4f.o"
# (Also drops the embedded LLVM bitcode, which confuses binutils' LTO plugin.)
arm-none-eabi-objcopy $(printf -- '--keep-global-symbol=%s ' "${exports[@]}") \
    --remove-section=.llvmbc --remove-section=.llvmcmd "$out/bbmpc_m4f.o"
rm -f "$lib_mcu" && arm-none-eabi-ar rcs "$lib_mcu" "$out/bbmpc_m4f.o"
surface="$(arm-none-eabi-readelf -sW "$out/bbmpc_m4f.o" |
    awk '($5 == "GLOBAL" || $5 == "WEAK") && $7 != "UND" {print $8}' | sort | tr '\n' ' ')"
if [ "$surface" != "$(printf '%s\n' "${exports[@]}" | sort | tr '\n' ' ')" ]; then
    echo "mcu: FAILED: $lib_mcu exports more than the C ABI: $surface" >&2
    exit 1
fi
echo "mcu: $lib_mcu exports only: $surface"
cargo build --quiet --release --manifest-path crates/bbmpc-ffi/Cargo.toml --target-dir "$out/rust"
lib_host="$out/rust/release/libbbmpc_ffi.a"

# Same flight on both: no FMA contraction (the M4F has VFMA, x86_64 without -mfma none).
common=(-std=c99 -O2 -ffp-contract=off -Wall -Wextra -Werror -Icrates/bbmpc-ffi/include)
cc "${common[@]}" examples/mcu/host.c examples/mcu/flight.c "$lib_host" -lm -o "$out/host"
arm-none-eabi-gcc "${common[@]}" -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 \
    -ffunction-sections -fdata-sections examples/mcu/mcu.c examples/mcu/flight.c "$lib_mcu" \
    -T examples/mcu/mps2-an386.ld -nostartfiles --specs=rdimon.specs -Wl,--gc-sections \
    -Wl,--no-warn-execstack -Wl,-Map="$out/mcu.map" -lm -o "$out/mcu.elf"

"$out/host" > "$out/host.out"
# -icount shift=7: 128 ns of virtual time per instruction, so SysTick (25 MHz) counts 3.2
# per instruction; mcu.c calibrates the ratio on a loop of known length.
timeout 600 qemu-system-arm -M mps2-an386 -nographic -monitor none -serial none \
    -icount shift=7 -semihosting-config enable=on,target=native -kernel "$out/mcu.elf" > "$out/mcu.out"
grep -v '^bits' "$out/mcu.out"
if ! diff <(grep '^bits' "$out/host.out") <(grep '^bits' "$out/mcu.out"); then
    echo "mcu: FAILED: the Cortex-M4F commands differ from the host's" >&2
    exit 1
fi
echo "mcu: commands bit-identical to the host build ($(grep -c '^bits' "$out/mcu.out") lines, hashes of 3,072 updates x 2 flights and 3,072 racing ticks)"

# Flash and RAM of the library part: the input sections the link kept from the staticlib.
python3 - "$out/mcu.map" "$out/mcu.out" "$MAX_MEAN_INSTRUCTIONS" "$MAX_WORST_INSTRUCTIONS" \
    "$MAX_LIBRARY_FLASH" "$MAX_STACK" "$MAX_RACING_INSTRUCTIONS" "$MAX_ADAPTIVE_MEAN_INSTRUCTIONS" \
    "$MAX_ADAPTIVE_WORST_INSTRUCTIONS" <<'PY'
import re, sys
(map_path, out_path, max_mean, max_worst, max_flash, max_stack, max_racing, max_adaptive_mean,
 max_adaptive) = sys.argv[1:]
flash = 0
ram = 0
section = None
lines = open(map_path).read().split("Linker script and memory map", 1)[1].splitlines()
for line in lines:
    m = re.match(r"^ (\.\S+)\s*$", line)
    if m:
        section = m.group(1)
        continue
    m = re.match(r"^ (\.\S+)?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S*libbbmpc_m4f\.a\((\S+)\))", line)
    if not m:
        continue
    name = (m.group(1) or section or "")
    size = int(m.group(3), 16)
    if name.startswith((".data", ".bss")):
        ram += size
    elif name.startswith((".text", ".rodata", ".ARM")):
        flash += size
    section = None
total = flash
print(f"mcu: library flash {total} B (bbmpc, nalgebra, libm and the compiler_builtins they use; "
      f"what this link kept), library static RAM {ram} B")
text = open(out_path).read()
mean, worst = map(float, re.search(r"compensated instructions per update: mean (\d+) max (\d+)", text).groups())
adaptive = re.search(r"adaptive instructions per update: mean (\d+) max (\d+)", text)
adaptive_mean, adaptive_worst = int(adaptive.group(1)), int(adaptive.group(2))
stack_m = re.search(r"stack used by one update (\d+) bytes compensated, (\d+) adaptive", text)
# Both ticks: the adaptive one (estimation on, coupled loop) is the deeper (issue 24: <= 1 KB).
stack = max(int(stack_m.group(1)), int(stack_m.group(2)))
racing = re.search(r"racing tick \(look-ahead \+ update\) instructions per update: mean (\d+) max (\d+)", text)
race_mean, race_worst = int(racing.group(1)), int(racing.group(2))
race_stack = int(re.search(r"stack used by one racing tick (\d+) bytes", text).group(1))
stack = max(stack, race_stack)
gates = int(re.search(r"racing: (\d+) gates passed", text).group(1))
failed = []
if gates < 6:
    failed.append(f"the race passed {gates} < 6 gates")
if race_worst > int(max_racing):
    failed.append(f"racing tick max {race_worst} > {max_racing} instructions")
if mean > float(max_mean):
    failed.append(f"mean {mean:.0f} > {max_mean} instructions per update")
if worst > float(max_worst):
    failed.append(f"max {worst:.0f} > {max_worst} instructions per update")
if adaptive_mean > int(max_adaptive_mean):
    failed.append(f"adaptive mean {adaptive_mean} > {max_adaptive_mean} instructions per update")
if adaptive_worst > int(max_adaptive):
    failed.append(f"adaptive max {adaptive_worst} > {max_adaptive} instructions per update")
if total > int(max_flash):
    failed.append(f"library flash {total} > {max_flash} B")
if stack > int(max_stack):
    failed.append(f"stack {stack} > {max_stack} B")
if failed:
    sys.exit("mcu: FAILED: " + "; ".join(failed))
print(f"mcu: within budget (mean <= {max_mean}, max <= {max_worst} instructions; adaptive mean <= "
      f"{max_adaptive_mean}, max <= {max_adaptive}; "
      f"flash <= {max_flash} B; stack <= {max_stack} B; racing tick {race_mean} mean / {race_worst} max "
      f"<= {max_racing} instructions)")
PY
