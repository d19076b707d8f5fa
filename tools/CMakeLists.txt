# SPDX-License-Identifier: MIT
# The offline side of lucid, one folder per layer:
#   logio/     logs, CSVs, the schema decoder, the run record      (lucid::logio)
#   analysis/  run metrics, the calibration and its fits           (lucid::analysis, calibration, log_metrics)
#   replay/    recordings through the estimator and controller     (lucid::replay)
#   studies/   closed loop, sweeps, the predefined studies, runner (lucid::studies)
#   cli/       the `lucid` subcommands and the small executables: parse, call, print
#   shim/      the LD_PRELOAD queue shim for lcm-logger; python/ the analysis and figures

# --- logio: CSV, LCM logs, the schema-driven decoder over the embedded lcmtypes/*.lcm, and the
# build's source revision (both generated into the build tree).
set(tools_gen "${CMAKE_CURRENT_BINARY_DIR}/gen")
file(GLOB lucid_lcm_files CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/lcmtypes/*.lcm")
add_custom_command(
  OUTPUT "${tools_gen}/lcm_sources.cpp"
  COMMAND ${CMAKE_COMMAND} "-DOUT=${tools_gen}/lcm_sources.cpp" "-DSOURCES=${lucid_lcm_files}"
          -P "${PROJECT_SOURCE_DIR}/cmake/EmbedLcm.cmake"
  DEPENDS ${lucid_lcm_files} "${PROJECT_SOURCE_DIR}/cmake/EmbedLcm.cmake"
  COMMENT "Embedding lcmtypes/*.lcm for the schema reader"
  VERBATIM)
# Runs at every build; rewrites the file only when the revision changed.
add_custom_target(lucid_git_revision
  COMMAND ${CMAKE_COMMAND} "-DOUT=${tools_gen}/git_revision.cpp" "-DSOURCE_DIR=${PROJECT_SOURCE_DIR}"
          -P "${PROJECT_SOURCE_DIR}/cmake/GitRevision.cmake"
  BYPRODUCTS "${tools_gen}/git_revision.cpp"
  COMMENT "Source revision"
  VERBATIM)
add_library(lucid_logio STATIC logio/src/csv.cpp logio/src/lcm_log.cpp logio/src/lcm_schema.cpp
                               logio/src/decoded_log.cpp logio/src/run_info.cpp logio/src/logger_sync.cpp
                               logio/src/export_writers.cpp
                               "${tools_gen}/lcm_sources.cpp" "${tools_gen}/git_revision.cpp")
add_dependencies(lucid_logio lucid_git_revision)
add_library(lucid::logio ALIAS lucid_logio)
target_include_directories(lucid_logio PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/logio/include")
target_link_libraries(lucid_logio PUBLIC lucid::config lucid::lcmtypes PRIVATE PkgConfig::MATIO lucid::build_flags)
target_compile_definitions(lucid_logio PRIVATE LUCID_VERSION="${PROJECT_VERSION}")

# --- analysis: run statistics (header-only), the calibration procedure and its fits, and the
# metrics of a recorded run.
add_library(lucid_analysis INTERFACE)
add_library(lucid::analysis ALIAS lucid_analysis)
target_include_directories(lucid_analysis INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/analysis/include")
add_library(lucid_calibration STATIC analysis/src/calibration_fits.cpp analysis/src/calibration.cpp)
add_library(lucid::calibration ALIAS lucid_calibration)
target_link_libraries(lucid_calibration PUBLIC lucid::analysis lucid::logio lucid::estimator Eigen3::Eigen
                      PRIVATE lucid::estimator_setup lucid::build_flags)
add_library(lucid_log_metrics STATIC analysis/src/log_metrics.cpp)
add_library(lucid::log_metrics ALIAS lucid_log_metrics)
target_link_libraries(lucid_log_metrics PUBLIC lucid::analysis lucid::logio nlohmann_json::nlohmann_json
                      PRIVATE lucid::lcmtypes lucid::build_flags)

# --- replay: logs and CSVs through the estimator and controller cores (lucid replay, the golden test).
add_library(lucid_replay STATIC replay/src/replay.cpp replay/src/estimate_log.cpp replay/src/log_replay.cpp
                               replay/src/republisher.cpp)
add_library(lucid::replay ALIAS lucid_replay)
target_include_directories(lucid_replay PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/replay/include")
target_link_libraries(lucid_replay
  PUBLIC lucid::logio
  PRIVATE lucid::estimator_node lucid::estimator_setup lucid::controller_setup lucid::lcmtypes lucid::build_flags)

# --- studies: the in-process closed loop, the sensitivity runs, sweeps, the predefined studies
# and their one parallel runner (tests, benchmarks, lucid sweep).
add_library(lucid_studies STATIC studies/src/closed_loop.cpp studies/src/sensitivity.cpp studies/src/sweep.cpp
                                 studies/src/sweep_specs.cpp studies/src/studies.cpp)
add_library(lucid::studies ALIAS lucid_studies)
target_include_directories(lucid_studies PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/studies/include")
target_link_libraries(lucid_studies
  PUBLIC lucid::config
  PRIVATE lucid::analysis lucid::estimator_setup lucid::plant_sim_setup lucid::controller_setup lucid::build_flags)

# --- cli
add_executable(lucid cli/lucid_main.cpp cli/cli_common.cpp cli/calibrate_cmd.cpp cli/estimate_cmd.cpp cli/params_cmd.cpp cli/link_budget_cmd.cpp cli/tune_cmd.cpp cli/request_cmd.cpp cli/keygen_cmd.cpp cli/export_cmd.cpp
                     cli/record_cmd.cpp cli/replay_cmd.cpp cli/metrics_cmd.cpp cli/plot_cmd.cpp cli/sweep_cmd.cpp cli/simulate_cmd.cpp cli/request_tare.cpp)
target_compile_definitions(lucid PRIVATE LUCID_SOURCE_DIR="${PROJECT_SOURCE_DIR}" LUCID_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_link_libraries(lucid PRIVATE lucid::link lucid::log_metrics lucid::calibration lucid::replay
                      lucid::studies PkgConfig::MATIO lucid::logio lucid::estimator_setup lucid::controller_setup
                      lucid::config lucid::lcmtypes lucid::build_flags)

add_executable(lucid-closed-loop cli/closed_loop_main.cpp)
target_link_libraries(lucid-closed-loop PRIVATE lucid::studies lucid::build_flags)

add_executable(lucid-lcm-ping cli/lcm_ping_main.cpp)
target_link_libraries(lucid-lcm-ping PRIVATE lucid::config lucid::lcmtypes lucid::build_flags)

add_executable(lucid-lcm-flood cli/lcm_flood_main.cpp)
target_link_libraries(lucid-lcm-flood PRIVATE lucid::config lucid::lcmtypes lucid::build_flags)

# --- shim: LD_PRELOAD shim that sizes lcm-logger's subscription queue (see the source).
add_library(lucid_lcm_queue_shim SHARED shim/lcm_queue_shim.c)
target_link_libraries(lucid_lcm_queue_shim PRIVATE PkgConfig::LCM ${CMAKE_DL_LIBS})
set_target_properties(lucid_lcm_queue_shim PROPERTIES OUTPUT_NAME lucid_lcm_queue_shim)

# --- scripts/bench sim-speed: the in-process closed loop's cost per tick and its parts.
find_package(benchmark REQUIRED)
add_executable(lucid-bench-sim-speed bench/sim_speed_bench.cpp)
target_link_libraries(lucid-bench-sim-speed PRIVATE lucid::studies lucid::estimator_setup lucid::plant_sim_setup
                      lucid::controller_setup lucid::config benchmark::benchmark lucid::build_flags)
