# SPDX-License-Identifier: MIT
# The firmware check ELF for the Cortex-M4F, built with cmake/arm-none-eabi.cmake. The host
# build runs this project as an ExternalProject (firmware/CMakeLists.txt): ninja's depfiles
# then track every header the firmware includes, so touching any core header rebuilds the ELF.
cmake_minimum_required(VERSION 3.16)
project(lucid_firmware CXX ASM)

set(LUCID_SOURCE_DIR "" CACHE PATH "the lucid source tree")
set(LUCID_FW_GEN "" CACHE PATH "the host build's generated firmware input (fw_input.hpp)")
set(LUCID_EIGEN_INCLUDE "" CACHE PATH "Eigen's include directory")
foreach(v LUCID_SOURCE_DIR LUCID_FW_GEN LUCID_EIGEN_INCLUDE)
  if(NOT ${v})
    message(FATAL_ERROR "${v} is not set: configure this project through the host build")
  endif()
endforeach()

set(fw_src "${LUCID_SOURCE_DIR}/firmware/src")
# The Cortex-M4F with its single-precision FPU and the hard-float ABI, and newlib-nano: for
# compiler and linker alike (else the linker picks soft-float multilibs, and newlib-nano's
# headers differ from full newlib's).
set(fw_arch -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -specs=nano.specs)

# One ELF: its sources, its compile definitions.
function(lucid_firmware name)
  cmake_parse_arguments(FW "" "" "SOURCES;DEFINITIONS" ${ARGN})
  add_executable(${name} ${FW_SOURCES} "${fw_src}/semihosting.cpp" "${fw_src}/startup.S")
  target_include_directories(${name} PRIVATE "${fw_src}" "${LUCID_FW_GEN}" "${LUCID_SOURCE_DIR}/core/include"
                                             "${LUCID_SOURCE_DIR}/estimator/include"
                                             "${LUCID_SOURCE_DIR}/controller/include"
                                             "${LUCID_SOURCE_DIR}/hw_bridge/include")
  target_include_directories(${name} SYSTEM PRIVATE "${LUCID_EIGEN_INCLUDE}")
  target_compile_definitions(${name} PRIVATE LUCID_FW_TARGET LUCID_FW_SCALAR=float EIGEN_NO_MALLOC EIGEN_NO_DEBUG
                                             EIGEN_NO_IO ${FW_DEFINITIONS})
  # -ffp-contract=off -fno-math-errno: the flags that make host and target float results identical.
  target_compile_options(${name} PRIVATE
    ${fw_arch} -O2 -g -ffp-contract=off -fno-math-errno
    $<$<COMPILE_LANGUAGE:CXX>:-std=c++17 -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit
                              -Wall -Wextra -Wdouble-promotion -Werror>
    -ffunction-sections -fdata-sections)
  target_link_options(${name} PRIVATE
    ${fw_arch} -nostartfiles -specs=nosys.specs "-T${fw_src}/stm32f405.ld" -Wl,--gc-sections
    # Proof of no heap: any reference to the allocator fails the link.
    "-Wl,--wrap=malloc,--wrap=free,--wrap=calloc,--wrap=realloc,--wrap=_malloc_r,--wrap=_free_r,--wrap=_sbrk,--wrap=_sbrk_r")
  set_target_properties(${name} PROPERTIES LINK_DEPENDS "${fw_src}/stm32f405.ld" SUFFIX "")
endfunction()

# The check: the cores over a fixed input, compared with the host (firmware/run_check.sh).
lucid_firmware(lucid_fw_check.elf SOURCES "${fw_src}/estimator_check.cpp")
# The board firmware: processor in the loop (run under QEMU) and the bench drivers (silicon).
lucid_firmware(lucid_fw_pil.elf SOURCES "${fw_src}/board_main.cpp" DEFINITIONS LUCID_FW_IO_PIL)
lucid_firmware(lucid_fw_bench.elf SOURCES "${fw_src}/board_main.cpp" DEFINITIONS LUCID_FW_IO_BENCH)
