# SPDX-License-Identifier: MIT
# The configuration of a process set: SystemConfig gathers every package's parameter tables
# (common: the bench; plant_sim, estimator, controller: their own), the cross-package checks,
# `--config` / `--section.key` on the command line, and config/bench.toml, the bench's file.
add_library(lucid_config STATIC src/config.cpp)
add_library(lucid::config ALIAS lucid_config)
target_include_directories(lucid_config PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_compile_definitions(lucid_config PRIVATE LUCID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(lucid_config
  PUBLIC lucid::common lucid::estimator_params lucid::controller_params lucid::plant_sim_params
         lucid::hw_bridge_params
  PRIVATE lucid::build_flags)
