/* SPDX-License-Identifier: MIT
 * STM32F405: 1 MiB flash at 0x08000000, 128 KiB SRAM at 0x20000000 (QEMU does not model the
 * CCM). No heap: malloc & co. are wrapped to undefined symbols at link time. */
MEMORY
{
  FLASH (rx) : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 128K
}
_stack_top = ORIGIN(RAM) + LENGTH(RAM);
ENTRY(reset_handler)
SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
  .text : { *(.text*) *(.rodata*) KEEP(*(.init)) KEEP(*(.fini)) } > FLASH
  .ARM.exidx : { *(.ARM.exidx*) } > FLASH
  .init_array : { __init_array_start = .; KEEP(*(.preinit_array*)) KEEP(*(SORT(.init_array.*))) KEEP(*(.init_array*)) __init_array_end = .; } > FLASH
  .data : { _data_start = .; *(.data*) . = ALIGN(4); _data_end = .; } > RAM AT > FLASH
  _data_load = LOADADDR(.data);
  .bss (NOLOAD) : { _bss_start = .; *(.bss*) *(COMMON) . = ALIGN(4); _bss_end = .; } > RAM
  /* Neither the startup code (no copy, no zeroing) nor a loader writes it: what a warm reset
   * (watchdog, brown-out, NVIC, QEMU's system_reset) leaves in RAM. */
  .noinit (NOLOAD) : { *(.noinit*) } > RAM
}
