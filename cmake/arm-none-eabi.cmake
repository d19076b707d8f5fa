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

# The flags (-mcpu, -mfpu, newlib-nano, ...) are set on the target in firmware/target, not
# here: *_FLAGS_INIT apply only at the first configure, so an edit would never reach an
# existing build tree.

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
