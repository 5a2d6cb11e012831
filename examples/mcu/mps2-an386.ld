/* QEMU's mps2-an386 (Cortex-M4F; the same map as an385/an500): 4 MiB of code SRAM at 0,
 * 4 MiB of data SRAM at 0x20000000. Code and read-only data in "FLASH", the rest in RAM. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
ENTRY(reset_handler)
_stack_size = 16K;

SECTIONS
{
    .vectors : { KEEP(*(.vectors)) } > FLASH
    .text : { *(.text .text.*) *(.glue_7) *(.glue_7t) KEEP(*(.init)) KEEP(*(.fini)) } > FLASH
    .rodata : { *(.rodata .rodata.*) } > FLASH
    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
    .ARM.exidx : { __exidx_start = .; *(.ARM.exidx* .gnu.linkonce.armexidx.*) __exidx_end = .; } > FLASH
    .init_array : { __init_array_start = .; KEEP(*(SORT(.init_array.*))) KEEP(*(.init_array)) __init_array_end = .; } > FLASH
    .fini_array : { __fini_array_start = .; KEEP(*(.fini_array*)) __fini_array_end = .; } > FLASH
    __preinit_array_start = .; __preinit_array_end = .;
    _sidata = LOADADDR(.data);
    .data : { _sdata = .; *(.data .data.*) . = ALIGN(4); _edata = .; } > RAM AT > FLASH
    .bss (NOLOAD) : { _sbss = .; __bss_start__ = .; *(.bss .bss.* COMMON) . = ALIGN(8); _ebss = .; __bss_end__ = .; } > RAM
    /* newlib's malloc (printf) grows from `end` toward the stack. */
    end = .; _end = .;
    .stack (NOLOAD) : { . = ALIGN(8); _sstack = .; . = . + _stack_size; _estack = .; } > RAM
    __HeapLimit = _sstack;
}
