/* Cortex-A53 on QEMU's virt machine: RAM from 0x40000000 (run with -m 256M). QEMU loads the
 * ELF's segments at their addresses and enters _start at EL1. */
MEMORY
{
  RAM (rwx) : ORIGIN = 0x40080000, LENGTH = 200M
}

ENTRY(_start)

SECTIONS
{
  .text : { KEEP(*(.text.boot)) *(.text .text.*) } > RAM
  .rodata : ALIGN(16) { *(.rodata .rodata.*) } > RAM
  .data : ALIGN(16) { *(.data .data.*) } > RAM
  .bss (NOLOAD) : ALIGN(16) { __sbss = .; *(.bss .bss.*) *(COMMON) . = ALIGN(16); __ebss = .; } > RAM
  . = ALIGN(16);
  __stack_bottom = .;
  __stack_top = __stack_bottom + 16M; /* ample: the painting measures the use (cortex-m7.ld) */
  /DISCARD/ : { *(.eh_frame .eh_frame_hdr) }
}
