# SPDX-License-Identifier: MIT
# Process runtime shared by every lucid executable: config, LCM bus, logging, signals.
# Not for the MCU: the portable cores (estimator, controller, plant) do not depend on it,
# except seq_tracker.hpp and histogram.hpp, which are header-only and allocation-free.
add_library(lucid_common STATIC src/config.cpp src/toml_lite.cpp src/bus.cpp src/process.cpp src/file_io.cpp)
add_library(lucid::common ALIAS lucid_common)
target_include_directories(lucid_common PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_compile_definitions(lucid_common PRIVATE LUCID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(lucid_common
  PUBLIC lucid::core PkgConfig::LCM CLI11::CLI11 spdlog::spdlog Threads::Threads
  PRIVATE lucid::build_flags)
