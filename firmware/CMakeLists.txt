# SPDX-License-Identifier: MIT
# The firmware check: the estimator and controller cores cross-compiled for the Cortex-M4F (STM32F405), run
# under QEMU, compared bit for bit with the host float build of the same source.

# Fixed input and the host-discretised model, generated into the build tree.
add_executable(lucid-fw-make-input src/make_input.cpp)
target_link_libraries(lucid-fw-make-input PRIVATE lucid::estimator_setup lucid::plant_sim_setup lucid::controller_setup
                      lucid::build_flags)
set(fw_gen "${CMAKE_CURRENT_BINARY_DIR}/gen")
add_custom_command(
  OUTPUT "${fw_gen}/fw_input.hpp"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${fw_gen}"
  COMMAND lucid-fw-make-input "${fw_gen}/fw_input.hpp"
  DEPENDS lucid-fw-make-input
  COMMENT "firmware check input (10 000 samples, discretised model)"
  VERBATIM)
add_custom_target(lucid_fw_input DEPENDS "${fw_gen}/fw_input.hpp")

# Flags that make host and target float results identical: no fused multiply-add, no SSE
# vectorisation in Eigen, inline sqrt.
set(LUCID_FW_EXACT_FLAGS -ffp-contract=off -fno-math-errno)

foreach(scalar float double)
  add_executable(lucid-fw-check-host-${scalar} src/estimator_check.cpp src/host_platform.cpp)
  add_dependencies(lucid-fw-check-host-${scalar} lucid_fw_input)
  target_include_directories(lucid-fw-check-host-${scalar} PRIVATE src "${fw_gen}")
  target_compile_definitions(lucid-fw-check-host-${scalar} PRIVATE LUCID_FW_SCALAR=${scalar} EIGEN_DONT_VECTORIZE
                                                                    EIGEN_NO_DEBUG)
  target_compile_options(lucid-fw-check-host-${scalar} PRIVATE ${LUCID_FW_EXACT_FLAGS})
  target_link_libraries(lucid-fw-check-host-${scalar} PRIVATE lucid::estimator lucid::controller)
endforeach()

find_program(LUCID_ARM_GXX arm-none-eabi-g++)
if(LUCID_ARM_GXX)
  get_target_property(eigen_include Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  set(fw_elf "${CMAKE_CURRENT_BINARY_DIR}/lucid_fw_check.elf")
  set(fw_sources src/estimator_check.cpp src/semihosting.cpp src/startup.S)
  set(fw_arch -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard)
  add_custom_command(
    OUTPUT "${fw_elf}"
    COMMAND "${LUCID_ARM_GXX}" ${fw_arch} -O2 -g ${LUCID_FW_EXACT_FLAGS} -std=c++17 -fno-exceptions -fno-rtti
            -fno-threadsafe-statics -fno-use-cxa-atexit -ffunction-sections -fdata-sections
            -Wall -Wextra -Wdouble-promotion -Werror
            -DLUCID_FW_TARGET -DLUCID_FW_SCALAR=float -DEIGEN_NO_MALLOC -DEIGEN_NO_DEBUG -DEIGEN_NO_IO
            -I "${CMAKE_CURRENT_SOURCE_DIR}/src" -I "${fw_gen}" -I "${PROJECT_SOURCE_DIR}/estimator/include"
            -I "${PROJECT_SOURCE_DIR}/controller/include"
            -isystem "${eigen_include}"
            ${fw_sources} -T "${CMAKE_CURRENT_SOURCE_DIR}/src/stm32f405.ld"
            -nostartfiles -specs=nano.specs -specs=nosys.specs -Wl,--gc-sections
            # Proof of no heap: any reference to the allocator fails the link.
            "-Wl,--wrap=malloc,--wrap=free,--wrap=calloc,--wrap=realloc,--wrap=_malloc_r,--wrap=_free_r,--wrap=_sbrk,--wrap=_sbrk_r"
            -o "${fw_elf}"
    DEPENDS ${fw_sources} src/platform.hpp src/stm32f405.ld "${fw_gen}/fw_input.hpp"
            "${PROJECT_SOURCE_DIR}/estimator/include/lucid/estimator/bench_estimator.hpp"
            "${PROJECT_SOURCE_DIR}/estimator/include/lucid/estimator/kalman_filter.hpp"
            "${PROJECT_SOURCE_DIR}/estimator/include/lucid/estimator/bench_model.hpp"
            "${PROJECT_SOURCE_DIR}/controller/include/lucid/controller/control_law.hpp"
            "${PROJECT_SOURCE_DIR}/controller/include/lucid/controller/supervisor.hpp"
    WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
    COMMENT "arm-none-eabi-g++: firmware check for the Cortex-M4F"
    VERBATIM)
  add_custom_target(lucid_fw_check_elf ALL DEPENDS "${fw_elf}")
  set(LUCID_FW_ELF "${fw_elf}" CACHE INTERNAL "")
else()
  message(WARNING "arm-none-eabi-g++ not found: the firmware check test will fail (run scripts/setup)")
  set(LUCID_FW_ELF "" CACHE INTERNAL "")
endif()
