/* Cortex-A53 on QEMU's virt machine: RAM from 0x40000000 (run with -m 256M). QEMU loads the
 * ELF's segments and enters _start at EL1. Two stacks after .bss (src/boot/a53.rs): the
 * interrupt stack (SP_EL1) and the thread stack (SP_EL0), far larger than the images need so
 * that the painting measures any use (cortex-m7.ld). */
MEMORY
{
  RAM (rwx) : ORIGIN = 0x40080000, LENGTH = 200M
}

ENTRY(_start)

SECTIONS
{
  .text : { KEEP(*(.text.boot)) *(.text .text.*) } > RAM
  .rodata : ALIGN(16) { *(.rodata .rodata.*) } > RAM
  .data : ALIGN(16) { __sdata = .; *(.data .data.*) . = ALIGN(16); __edata = .; } > RAM
  .bss (NOLOAD) : ALIGN(16) { __sbss = .; *(.bss .bss.*) *(COMMON) . = ALIGN(16); __ebss = .; } > RAM
  . = ALIGN(16);
  __irq_stack_bottom = .;
  __irq_stack_top = __irq_stack_bottom + 1M;
  __thread_stack_bottom = __irq_stack_top;
  __thread_stack_top = __thread_stack_bottom + 15M;
  /DISCARD/ : { *(.eh_frame .eh_frame_hdr) }
}
