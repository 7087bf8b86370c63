/* Cortex-M7 on QEMU's mps2-an500 (ARM AN500): ZBT SSRAM1 4 MiB at 0x00000000 (code, where the
 * vector table must be at reset: VTOR = 0), ZBT SSRAM2/3 4 MiB at 0x20000000 (data: the 0.81 MB
 * controller) and PSRAM 16 MiB at 0x60000000 (the stack). QEMU loads the ELF's segments. The
 * steps need about 5 KB of stack and sms20_init 13 KB (it arms in place); the whole PSRAM is the
 * stack so that the painting measures any use (see flight-image/README.md). */
MEMORY
{
  CODE  (rx)  : ORIGIN = 0x00000000, LENGTH = 1M
  STACK (rw)  : ORIGIN = 0x60000000, LENGTH = 16M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(reset)

SECTIONS
{
  .vector_table ORIGIN(CODE) : { KEEP(*(.vector_table)) } > CODE
  .text : { *(.text.reset) *(.text .text.*) } > CODE
  .rodata : { *(.rodata .rodata.*) . = ALIGN(4); } > CODE
  .data : ALIGN(8) { __sdata = .; *(.data .data.*) . = ALIGN(4); __edata = .; } > RAM AT > CODE
  __sidata = LOADADDR(.data);
  .bss (NOLOAD) : ALIGN(8) { __sbss = .; *(.bss .bss.*) *(COMMON) . = ALIGN(4); __ebss = .; } > RAM
  __stack_bottom = ORIGIN(STACK);
  __stack_top = ORIGIN(STACK) + LENGTH(STACK);
  /DISCARD/ : { *(.ARM.exidx .ARM.exidx.* .ARM.extab.*) }
}
