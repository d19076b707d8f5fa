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

# lucid-fw-pil-replay: the board firmware's loop (BoardRunner, BoardLoop<float>, PilIo) built for
# the host with the same float flags: a PIL run's captured bytes replayed through it must give
# the firmware's frames bit for bit.
add_executable(lucid-fw-pil-replay src/pil_replay.cpp)
target_compile_definitions(lucid-fw-pil-replay PRIVATE EIGEN_DONT_VECTORIZE EIGEN_NO_DEBUG)
target_compile_options(lucid-fw-pil-replay PRIVATE ${LUCID_FW_EXACT_FLAGS})
target_link_libraries(lucid-fw-pil-replay PRIVATE lucid::link)

find_program(LUCID_ARM_GXX arm-none-eabi-g++)
if(LUCID_ARM_GXX)
  # The target build is a CMake project of its own (firmware/target) on the toolchain file
  # cmake/arm-none-eabi.cmake, run as an ExternalProject: its ninja tracks every header the
  # firmware includes (depfiles), and BUILD_ALWAYS asks it on every host build, a no-op when
  # nothing changed. (The hand-listed DEPENDS it replaces missed discretize.hpp and sensor_bits.hpp.)
  include(ExternalProject)
  get_target_property(eigen_include Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  list(GET eigen_include 0 eigen_include)  # one directory (Eigen/Core under it): no list through CMAKE_ARGS
  set(fw_target_dir "${CMAKE_CURRENT_BINARY_DIR}/target")
  set(fw_elf "${fw_target_dir}/lucid_fw_check.elf")
  ExternalProject_Add(lucid_fw_target
    SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/target"
    BINARY_DIR "${fw_target_dir}"
    CMAKE_GENERATOR "${CMAKE_GENERATOR}"
    CMAKE_ARGS "-DCMAKE_TOOLCHAIN_FILE=${PROJECT_SOURCE_DIR}/cmake/arm-none-eabi.cmake"
               "-DLUCID_SOURCE_DIR=${PROJECT_SOURCE_DIR}" "-DLUCID_FW_GEN=${fw_gen}"
               "-DLUCID_EIGEN_INCLUDE=${eigen_include}" -DCMAKE_BUILD_TYPE=
    BUILD_ALWAYS ON
    INSTALL_COMMAND ""
    BUILD_BYPRODUCTS "${fw_elf}" "${fw_target_dir}/lucid_fw_pil.elf" "${fw_target_dir}/lucid_fw_bench.elf"
    DEPENDS lucid_fw_input
    USES_TERMINAL_BUILD OFF)
  add_custom_target(lucid_fw_check_elf ALL DEPENDS lucid_fw_target)
  set(LUCID_FW_ELF "${fw_elf}" CACHE INTERNAL "")
  set(LUCID_FW_PIL_ELF "${fw_target_dir}/lucid_fw_pil.elf" CACHE INTERNAL "")
  set(LUCID_FW_BENCH_ELF "${fw_target_dir}/lucid_fw_bench.elf" CACHE INTERNAL "")
  set(LUCID_EIGEN_INCLUDE "${eigen_include}" CACHE INTERNAL "")
else()
  message(WARNING "arm-none-eabi-g++ not found: the firmware check test will fail (run scripts/setup)")
  set(LUCID_FW_ELF "" CACHE INTERNAL "")
  set(LUCID_FW_PIL_ELF "" CACHE INTERNAL "")
  set(LUCID_FW_BENCH_ELF "" CACHE INTERNAL "")
endif()
