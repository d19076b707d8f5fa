# SPDX-License-Identifier: MIT
# The run metrics, computed one way for every tool (header-only; the Python module is checked
# against it by tools.python_metrics).
add_library(lucid_analysis INTERFACE)
add_library(lucid::analysis ALIAS lucid_analysis)
target_include_directories(lucid_analysis INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/analysis/include")

# The calibration fits of lucid calibrate (Eigen least squares), unit-tested directly.
add_library(lucid_calibration_fits STATIC analysis/src/calibration_fits.cpp)
add_library(lucid::calibration_fits ALIAS lucid_calibration_fits)
target_link_libraries(lucid_calibration_fits PUBLIC lucid::analysis Eigen3::Eigen PRIVATE lucid::build_flags)

# In-process closed loop and the estimator sensitivity study (tests, benchmarks, sweeps).
add_library(lucid_closed_loop STATIC src/closed_loop.cpp src/sensitivity.cpp src/sweep.cpp src/studies.cpp)
add_library(lucid::closed_loop ALIAS lucid_closed_loop)
target_include_directories(lucid_closed_loop PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(lucid_closed_loop
  PUBLIC lucid::common
  PRIVATE lucid::analysis lucid::estimator_setup lucid::plant_sim_setup lucid::controller_setup lucid::build_flags)

add_executable(lucid-closed-loop src/closed_loop_main.cpp)
target_link_libraries(lucid-closed-loop PRIVATE lucid::closed_loop lucid::build_flags)

add_executable(lucid-lcm-ping src/lcm_ping_main.cpp)
target_link_libraries(lucid-lcm-ping PRIVATE lucid::common lucid::lcmtypes lucid::build_flags)

# LD_PRELOAD shim that sizes lcm-logger's subscription queue (see the source).
add_library(lucid_lcm_queue_shim SHARED shim/lcm_queue_shim.c)
target_link_libraries(lucid_lcm_queue_shim PRIVATE PkgConfig::LCM ${CMAKE_DL_LIBS})
set_target_properties(lucid_lcm_queue_shim PROPERTIES OUTPUT_NAME lucid_lcm_queue_shim)

# Offline I/O: CSV, LCM logs, the schema-driven decoder over the embedded lcmtypes/*.lcm, and
# the build's source revision (both generated into the build tree).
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
add_library(lucid_csv STATIC src/csv.cpp src/lcm_log.cpp src/lcm_schema.cpp src/decoded_log.cpp src/run_info.cpp
                             "${tools_gen}/lcm_sources.cpp"
                             "${tools_gen}/git_revision.cpp")
add_dependencies(lucid_csv lucid_git_revision)
add_library(lucid::csv ALIAS lucid_csv)
target_include_directories(lucid_csv PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(lucid_csv PUBLIC lucid::common lucid::lcmtypes PRIVATE lucid::build_flags)
target_compile_definitions(lucid_csv PRIVATE LUCID_VERSION="${PROJECT_VERSION}")

# Replay of logs and CSVs through the estimator and controller cores (lucid replay, the golden test).
add_library(lucid_replay STATIC src/replay.cpp)
add_library(lucid::replay ALIAS lucid_replay)
target_link_libraries(lucid_replay
  PUBLIC lucid::csv
  PRIVATE lucid::estimator_node lucid::controller_setup lucid::lcmtypes lucid::build_flags)

add_executable(lucid src/lucid_main.cpp src/calibrate_cmd.cpp src/tune_cmd.cpp src/request_cmd.cpp src/export_cmd.cpp src/record_cmd.cpp
                     src/replay_cmd.cpp src/metrics_cmd.cpp src/plot_cmd.cpp src/sweep_cmd.cpp)
target_compile_definitions(lucid PRIVATE LUCID_SOURCE_DIR="${PROJECT_SOURCE_DIR}" LUCID_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_link_libraries(lucid PRIVATE nlohmann_json::nlohmann_json lucid::analysis lucid::calibration_fits lucid::replay lucid::closed_loop PkgConfig::MATIO lucid::csv lucid::estimator_setup lucid::controller_setup lucid::common
                      lucid::lcmtypes lucid::build_flags)


