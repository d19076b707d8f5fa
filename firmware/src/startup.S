/* SPDX-License-Identifier: MIT
 * Cortex-M4F start-up for the STM32F405 (QEMU netduinoplus2): vector table with the chip's
 * interrupts, FPU enable before any float instruction, .data copy, .bss clear, static
 * constructors, main(), semihosting exit.
 * Every fault reports over semihosting and exits with code 3, so a fault never hangs. */
  .syntax unified
  .cpu cortex-m4
  .fpu fpv4-sp-d16
  .thumb

  .section .isr_vector, "a", %progbits
  .align 2
  .global vector_table
vector_table:
  .word _stack_top
  .word reset_handler
  .word fault_handler /* NMI */
  .word fault_handler /* HardFault */
  .word fault_handler /* MemManage */
  .word fault_handler /* BusFault */
  .word fault_handler /* UsageFault */
  .word 0, 0, 0, 0
  .word fault_handler /* SVCall */
  .word fault_handler /* DebugMon */
  .word 0
  .word fault_handler /* PendSV */
  .word SysTick_Handler /* the board firmware's 5 kHz loop; the check program only reads the counter */
  /* The STM32F405's 82 interrupts (RM0090 table 61): the board firmware defines TIM2 (28) and
   * USART1 (37); every other one, and these where a program does not define them, is a fault. */
  .rept 28
  .word fault_handler
  .endr
  .word TIM2_IRQHandler   /* 28 */
  .rept 8
  .word fault_handler
  .endr
  .word USART1_IRQHandler /* 37 */
  .rept 44
  .word fault_handler
  .endr

  .text
  .thumb_func
  .global reset_handler
reset_handler:
  /* CPACR |= 0xF << 20: full access to CP10/CP11 (the FPU) */
  ldr r0, =0xE000ED88
  ldr r1, [r0]
  orr r1, r1, #(0xF << 20)
  str r1, [r0]
  dsb
  isb
  /* copy .data from flash */
  ldr r0, =_data_load
  ldr r1, =_data_start
  ldr r2, =_data_end
1:
  cmp r1, r2
  bge 2f
  ldr r3, [r0], #4
  str r3, [r1], #4
  b 1b
2:
  /* clear .bss */
  ldr r1, =_bss_start
  ldr r2, =_bss_end
  movs r3, #0
3:
  cmp r1, r2
  bge 4f
  str r3, [r1], #4
  b 3b
4:
  /* static constructors (none in the board firmware, but never skipped if one appears) */
  ldr r4, =__init_array_start
  ldr r5, =__init_array_end
7:
  cmp r4, r5
  bge 8f
  ldr r3, [r4], #4
  blx r3
  b 7b
8:
  bl main
  bl semihost_exit
5:
  b 5b

  /* A program may define its own fault_handler (the board firmware zeroes its actuator first). */
  .thumb_func
  .weak fault_handler
fault_handler:
  movs r0, #3
  bl semihost_exit
6:
  b 6b

  .weak SysTick_Handler
  .thumb_set SysTick_Handler, fault_handler
  .weak TIM2_IRQHandler
  .thumb_set TIM2_IRQHandler, fault_handler
  .weak USART1_IRQHandler
  .thumb_set USART1_IRQHandler, fault_handler
