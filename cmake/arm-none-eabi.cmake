# SPDX-License-Identifier: MIT
# Toolchain file for the STM32F405 (Cortex-M4F, single-precision FPU, hard-float ABI) with
# Debian's gcc-arm-none-eabi + newlib-nano. Used by the firmware build (firmware/target),
# which the host build drives as an ExternalProject so that CMake and ninja track every header
# the firmware includes.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

find_program(LUCID_ARM_GCC arm-none-eabi-gcc REQUIRED)
find_program(LUCID_ARM_GXX arm-none-eabi-g++ REQUIRED)
set(CMAKE_C_COMPILER "${LUCID_ARM_GCC}")
set(CMAKE_CXX_COMPILER "${LUCID_ARM_GXX}")
set(CMAKE_ASM_COMPILER "${LUCID_ARM_GCC}")
# No operating system: CMake's compiler checks build a static library, not an executable.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# The arch flags go to compiler and linker alike (else the linker picks soft-float multilibs),
# and so does newlib-nano (its headers differ from full newlib's).
set(LUCID_ARM_ARCH_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -specs=nano.specs")
set(CMAKE_C_FLAGS_INIT "${LUCID_ARM_ARCH_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT "${LUCID_ARM_ARCH_FLAGS}")
set(CMAKE_ASM_FLAGS_INIT "${LUCID_ARM_ARCH_FLAGS}")
# CMake puts CMAKE_CXX_FLAGS (the arch flags) on the link line too.
set(CMAKE_EXE_LINKER_FLAGS_INIT "-nostartfiles -specs=nosys.specs")

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
