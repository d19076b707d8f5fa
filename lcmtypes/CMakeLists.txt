# SPDX-License-Identifier: MIT
# Generates the lucid LCM types into the build tree (never the source tree): C++ headers,
# a Java jar for lcm-spy, and a Python package (with the venv's lcm-gen 1.5.3, because
# Debian's 1.3.1 Python generator is broken on Python 3).
file(GLOB LUCID_LCM_FILES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.lcm")
set(gen_dir "${CMAKE_CURRENT_BINARY_DIR}/gen")

set(cpp_headers)
set(java_sources)
foreach(lcm_file IN LISTS LUCID_LCM_FILES)
  get_filename_component(type_name "${lcm_file}" NAME_WE)
  list(APPEND cpp_headers "${gen_dir}/cpp/lucid/${type_name}.hpp")
  list(APPEND java_sources "${gen_dir}/java/lucid/${type_name}.java")
endforeach()

add_custom_command(
  OUTPUT ${cpp_headers}
  COMMAND ${LCM_GEN} --cpp --cpp-std=c++11 --cpp-hpath "${gen_dir}/cpp" ${LUCID_LCM_FILES}
  DEPENDS ${LUCID_LCM_FILES}
  COMMENT "lcm-gen: C++ headers for the lucid LCM types"
  VERBATIM)
add_custom_target(lucid_lcmtypes_cpp DEPENDS ${cpp_headers})

add_library(lucid_lcmtypes INTERFACE)
add_library(lucid::lcmtypes ALIAS lucid_lcmtypes)
add_dependencies(lucid_lcmtypes lucid_lcmtypes_cpp)
# SYSTEM: generated code is not held to lucid's warning flags.
target_include_directories(lucid_lcmtypes SYSTEM INTERFACE "${gen_dir}/cpp")
target_link_libraries(lucid_lcmtypes INTERFACE PkgConfig::LCM)
# LCM 1.3.1's lcm_coretypes.h decodes a double through an int64_t pointer (a strict-aliasing
# violation). At -O2 GCC may then drop the stores: `lucid estimate LOG` read every double of
# sensor_sample_t as 0 until this flag (tests/tools/lcm_log_test.cpp caught it). Every target
# that encodes or decodes lucid types gets it.
target_compile_options(lucid_lcmtypes INTERFACE -fno-strict-aliasing)

# Java jar for lcm-spy (scripts/spy puts it on the class path).
find_package(Java COMPONENTS Development)
find_file(LCM_JAR lcm.jar PATHS /usr/share/java NO_DEFAULT_PATH)
if(Java_FOUND AND LCM_JAR)
  include(UseJava)
  add_custom_command(
    OUTPUT ${java_sources}
    COMMAND ${LCM_GEN} --java --jpath "${gen_dir}/java" ${LUCID_LCM_FILES}
    DEPENDS ${LUCID_LCM_FILES}
    COMMENT "lcm-gen: Java classes for the lucid LCM types"
    VERBATIM)
  add_jar(lucid_lcmtypes_jar SOURCES ${java_sources} INCLUDE_JARS "${LCM_JAR}"
          OUTPUT_NAME lucid_lcmtypes OUTPUT_DIR "${CMAKE_BINARY_DIR}/java")
  set(LUCID_TYPES_JAR "${CMAKE_BINARY_DIR}/java/lucid_lcmtypes.jar" CACHE INTERNAL "")
else()
  message(WARNING "Java or /usr/share/java/lcm.jar not found: no lcm-spy jar (run scripts/setup)")
endif()

# Python package: ${CMAKE_BINARY_DIR}/python/lucid/*.py
set(py_dir "${CMAKE_BINARY_DIR}/python")
if(EXISTS "${LUCID_VENV}/bin/lcm-gen")
  set(py_stamp "${py_dir}/lucid/__init__.py")
  add_custom_command(
    OUTPUT "${py_stamp}"
    COMMAND "${LUCID_VENV}/bin/lcm-gen" --python --ppath "${py_dir}" ${LUCID_LCM_FILES}
    DEPENDS ${LUCID_LCM_FILES}
    COMMENT "lcm-gen 1.5.3 (venv): Python modules for the lucid LCM types"
    VERBATIM)
  add_custom_target(lucid_lcmtypes_py ALL DEPENDS "${py_stamp}")
  set(LUCID_PYTHON "${LUCID_VENV}/bin/python" CACHE INTERNAL "")
else()
  message(WARNING "No Python venv at ${LUCID_VENV}: no Python types (run scripts/setup)")
endif()
set(LUCID_PYTHON_TYPES_DIR "${py_dir}" CACHE INTERNAL "")
