# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.22)
project(lucid VERSION 0.1.0 LANGUAGES C CXX)

option(LUCID_STRICT "Treat warnings as errors" OFF)
option(LUCID_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LUCID_FUZZ "Build the libFuzzer targets (clang; ASan + UBSan on all of lucid's code)" OFF)
option(BUILD_TESTING "Build the tests" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(LucidOptions)

find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)  # lucid export --format mat
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)  # authenticated requests (crypto_auth)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(tomlplusplus 3 REQUIRED)  # the config reader
find_program(LCM_GEN lcm-gen REQUIRED)

# The Python venv made by scripts/setup: its lcm-gen (1.5.3) generates the Python types,
# its interpreter runs the analysis tools and the Python-side tests.
set(LUCID_VENV "${CMAKE_CURRENT_SOURCE_DIR}/.venv" CACHE PATH "Python venv made by scripts/setup")

add_subdirectory(lcmtypes)
add_subdirectory(core)
add_subdirectory(common)
add_subdirectory(plant_sim)
add_subdirectory(estimator)
add_subdirectory(controller)
add_subdirectory(hw_bridge)
add_subdirectory(config)
add_subdirectory(tools)
add_subdirectory(firmware)

if(BUILD_TESTING)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
elseif(LUCID_FUZZ)
  add_subdirectory(tests/fuzz)  # a fuzz tree configured without the tests: the fuzzers alone
endif()
