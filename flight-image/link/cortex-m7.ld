/* Cortex-M7 on QEMU's mps2-an500 (ARM AN500): ZBT SSRAM1 4 MiB at 0x00000000 (code, where the
 * vector table must be at reset: VTOR = 0), ZBT SSRAM2/3 4 MiB at 0x20000000 (data: the
 * controller's slot) and PSRAM 16 MiB at 0x60000000 (the stacks). QEMU loads the ELF's
 * segments. Two stacks (src/boot/m7.rs): the interrupt stack (MSP, the handlers) and the
 * thread stack (PSP, the code thread mode runs); both far larger than the images need, so
 * that the painting measures any use (see flight-image/README.md). */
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
  __irq_stack_bottom = ORIGIN(STACK);
  __irq_stack_top = ORIGIN(STACK) + 1M;
  __thread_stack_bottom = __irq_stack_top;
  __thread_stack_top = ORIGIN(STACK) + LENGTH(STACK);
  /DISCARD/ : { *(.ARM.exidx .ARM.exidx.* .ARM.extab.*) }
}
