# SPDX-License-Identifier: MIT
# Portable core: header-only, fixed-size Eigen, no heap (also built for the Cortex-M4F).
add_library(lucid_estimator INTERFACE)
add_library(lucid::estimator ALIAS lucid_estimator)
target_include_directories(lucid_estimator INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(lucid_estimator INTERFACE Eigen3::Eigen lucid::core)

# Host wiring from lucid's config.
# The [estimator] and [calibration] parameter tables (host: lucid::config gathers every package's).
add_library(lucid_estimator_params STATIC src/params.cpp)
add_library(lucid::estimator_params ALIAS lucid_estimator_params)
target_include_directories(lucid_estimator_params PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/host/include")
target_link_libraries(lucid_estimator_params PUBLIC lucid::common PRIVATE lucid::build_flags)

add_library(lucid_estimator_setup STATIC src/bench_setup.cpp src/agnostic_setup.cpp src/ekf_setup.cpp
                                         src/any_estimator.cpp)
add_library(lucid::estimator_setup ALIAS lucid_estimator_setup)
# Host-only headers (config, LCM messages, the model factory) live in host/include.
target_include_directories(lucid_estimator_setup PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/host/include")
target_link_libraries(lucid_estimator_setup PUBLIC lucid::estimator lucid::config PRIVATE lucid::build_flags)

# The process as a node on the bus seam (host only: LCM types), shared with lucid replay.
add_library(lucid_estimator_node STATIC node/src/estimate_stream.cpp node/src/estimator_node.cpp)
add_library(lucid::estimator_node ALIAS lucid_estimator_node)
target_include_directories(lucid_estimator_node PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/node/include")
target_link_libraries(lucid_estimator_node PUBLIC lucid::estimator_setup lucid::config lucid::lcmtypes
                      PRIVATE lucid::build_flags)

add_executable(lucid-estimator src/estimator_main.cpp)
target_link_libraries(lucid-estimator PRIVATE lucid::estimator_node lucid::build_flags)

# scripts/bench kf-step: every model's step (Google Benchmark) against the bench filter written
# with dynamic-size Eigen, same run; `export` feeds the FilterPy comparison.
# It interposes malloc to count allocations, which ASan owns: not in a sanitizer build.
if(NOT LUCID_SANITIZE)
  find_package(benchmark REQUIRED)
  add_executable(lucid-bench-kf-step bench/kf_step_bench.cpp)
  target_link_libraries(lucid-bench-kf-step PRIVATE lucid::estimator_setup lucid::plant_sim_setup
    benchmark::benchmark nlohmann_json::nlohmann_json lucid::build_flags)
endif()
