# SPDX-License-Identifier: MIT
# Tests mirror the source tree. Every test gets its own UDP port when it uses LCM, so parallel
# ctest runs never hear each other (LCM 1.3.1 does not isolate groups on one port).
include(GoogleTest)

# SERIAL: tests (gtest names) that run alone, nothing beside them (real time that a loaded
# machine stalls at start-up: the test then measures the machine, not the code).
function(lucid_gtest name)
  cmake_parse_arguments(arg "" "" "SOURCES;LIBS;DEFINITIONS;PROPERTIES;SERIAL" ${ARGN})
  add_executable(${name} ${arg_SOURCES})
  target_link_libraries(${name} PRIVATE GTest::gtest_main ${arg_LIBS} lucid::build_flags)
  target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_compile_definitions(${name} PRIVATE ${arg_DEFINITIONS})
  if(arg_SERIAL)
    list(JOIN arg_SERIAL ":" serial)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${serial}" PROPERTIES TIMEOUT 300 ${arg_PROPERTIES})
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${serial}"
                         PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE ${arg_PROPERTIES})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 ${arg_PROPERTIES})
  endif()
endfunction()

# The portable cores: nothing but the core target (no host runtime, no LCM).
lucid_gtest(core_test
  SOURCES core/seq_tracker_test.cpp core/stream_guard_test.cpp core/command_gate_test.cpp core/rate_limiter_test.cpp
          core/lockstep_test.cpp core/sample_lateness_test.cpp
  LIBS lucid::core)

# The board link's codec: portable, so nothing but its own target.
lucid_gtest(link_test SOURCES hw_bridge/link/codec_test.cpp LIBS lucid::link)
# The board's checks against the host's tables and stability analysis.
lucid_gtest(board_test SOURCES hw_bridge/board/config_check_test.cpp hw_bridge/board/heartbeat_test.cpp
  hw_bridge/board/board_loop_test.cpp hw_bridge/board/board_runner_test.cpp LIBS lucid::hw_bridge lucid::controller_setup lucid::plant_sim_setup lucid::board_emu
  lucid::estimator_setup)
# lucid-hw-bridge against lucid-board-emu over a real pty, in one process.
lucid_gtest(bridge_test SOURCES hw_bridge/node/bridge_node_test.cpp LIBS lucid::hw_bridge_node lucid::board_emu)
# The fuzz targets (the link's frame decoder among them): their corpora replayed, and libFuzzer.
add_subdirectory(fuzz)

lucid_gtest(common_test
  SOURCES config/config_test.cpp common/params_test.cpp common/histogram_test.cpp common/file_io_test.cpp
          common/fake_bus_test.cpp common/spsc_queue_test.cpp common/process_test.cpp common/bus_test.cpp
          common/realtime_test.cpp common/request_auth_test.cpp
  LIBS lucid::config lucid::lcmtypes PkgConfig::SODIUM
  DEFINITIONS LUCID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

lucid_gtest(estimator_test
  SOURCES estimator/discretize_test.cpp estimator/kalman_filter_test.cpp estimator/bench_model_test.cpp
          estimator/bench_estimator_test.cpp estimator/steady_state_test.cpp estimator/interaction_ekf_test.cpp
          estimator/agnostic_model_test.cpp estimator/robot_force_filter_test.cpp estimator/portable_math_test.cpp
          estimator/covariance_schedule_test.cpp
  LIBS lucid::estimator_setup lucid::plant_sim_setup)

# Interposes malloc to prove the hot paths never allocate; ASan owns malloc, so not there.
if(NOT LUCID_SANITIZE)
  lucid_gtest(no_allocation_test
    SOURCES estimator/no_allocation_test.cpp
    LIBS lucid::estimator_node lucid::controller_node lucid::plant_sim_setup lucid::controller)
endif()

lucid_gtest(plant_sim_test
  SOURCES plant_sim/two_mass_plant_test.cpp plant_sim/sensor_model_test.cpp plant_sim/exact_tick_test.cpp
  LIBS lucid::plant_sim_setup)

lucid_gtest(controller_test
  SOURCES controller/control_law_test.cpp controller/supervisor_test.cpp controller/stability_test.cpp
          controller/setup_test.cpp
  LIBS lucid::controller_setup lucid::plant_sim_setup)

# The process nodes on an in-memory bus: no UDP, no processes, a fake clock.
lucid_gtest(node_test
  SOURCES estimator/node/estimate_stream_test.cpp controller/node/estimate_pairing_test.cpp
          controller/node/controller_node_test.cpp controller/node/composed_node_test.cpp
          plant_sim/node/plant_node_test.cpp
  LIBS lucid::estimator_node lucid::controller_node lucid::composed_node lucid::plant_sim_node lucid::studies)

lucid_gtest(closed_loop_test
  SOURCES tools/closed_loop_test.cpp tools/closed_loop_thesis_test.cpp tools/sensitivity_test.cpp
  LIBS lucid::studies lucid::plant_sim_setup lucid::controller_setup)

lucid_gtest(analysis_test
  SOURCES tools/analysis/run_stats_test.cpp tools/analysis/calibration_fits_test.cpp tools/analysis/calibration_test.cpp
          tools/analysis/log_metrics_test.cpp
  LIBS lucid::analysis lucid::calibration lucid::log_metrics lucid::lcmtypes PkgConfig::LCM)

lucid_gtest(tools_test
  SOURCES tools/csv_test.cpp tools/calibrate_estimate_test.cpp tools/controller_cli_test.cpp tools/lcm_log_test.cpp
          tools/lcm_schema_test.cpp tools/export_test.cpp tools/sweep_test.cpp tools/replay_test.cpp
          tools/golden_test.cpp tools/io_errors_test.cpp tools/damaged_log_test.cpp tools/parallel_test.cpp
          tools/log_replayer_test.cpp tools/export_writers_test.cpp tools/sweep_specs_test.cpp
          tools/replay/log_replay_test.cpp tools/logger_sync_test.cpp
          testing/process.cpp
  LIBS lucid::replay lucid::logio lucid::studies lucid::plant_sim_setup lucid::estimator_setup lucid::lcmtypes
       PkgConfig::MATIO
  DEFINITIONS LUCID_EXE="$<TARGET_FILE:lucid>" LUCID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(tools_test lucid)

# Launches the real processes over LCM.
lucid_gtest(system_test
  SOURCES system/lcm_lockstep_test.cpp system/controller_fault_test.cpp system/record_replay_test.cpp
          system/safety_test.cpp system/composed_node_test.cpp
          testing/process.cpp
  LIBS lucid::studies lucid::config lucid::lcmtypes lucid::logio
  DEFINITIONS
    LUCID_EXE="$<TARGET_FILE:lucid>"
    LUCID_PLANT_SIM_EXE="$<TARGET_FILE:lucid-plant-sim>"
    LUCID_ESTIMATOR_EXE="$<TARGET_FILE:lucid-estimator>"
    LUCID_CONTROLLER_EXE="$<TARGET_FILE:lucid-controller>"
    LUCID_NODE_EXE="$<TARGET_FILE:lucid-node>"
    LUCID_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  # Strict (on_estimate_loss = stop, 50 ticks): beside clang-tidy and a clang build its estimator
  # fell 10 ms behind at start-up twice in a row, in two clean-clone CI runs; alone it never did.
  SERIAL Safety.AKilledEstimatorWithStopReachesZeroWithin151Ticks)
add_dependencies(system_test lucid lucid-plant-sim lucid-estimator lucid-controller lucid-node)

# Command-line behaviour of every process: --help, bad options, bad config values.
add_test(NAME cli.errors
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/system/cli_errors_test.sh"
          $<TARGET_FILE:lucid-plant-sim> $<TARGET_FILE:lucid-estimator> $<TARGET_FILE:lucid-controller>
          $<TARGET_FILE:lucid> $<TARGET_FILE:lucid-hw-bridge>)

# A run recorded with lcm-logger decodes with the generated Python types and the Java jar.
add_test(NAME system.log_decodes
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/system/log_decode_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}"
          "${LUCID_PYTHON}" "${LUCID_TYPES_JAR}" 17420)
set_tests_properties(system.log_decodes PROPERTIES TIMEOUT 300)
# The Python metrics equal the C++ analysis library's on one recorded run.
add_test(NAME tools.python_metrics
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/tools/python_metrics_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}"
          "${LUCID_PYTHON}" $<TARGET_FILE:lucid> 17421)
set_tests_properties(tools.python_metrics PROPERTIES TIMEOUT 300)

# The fault matrix's reading of a trial, on recordings made with a known answer.
add_test(NAME tools.python_faults_analysis
  COMMAND env "PYTHONPATH=${PROJECT_SOURCE_DIR}/tools/python:${CMAKE_BINARY_DIR}/python"
          "${LUCID_PYTHON}" "${CMAKE_CURRENT_SOURCE_DIR}/tools/python/faults_analysis_test.py")
set_tests_properties(tools.python_faults_analysis PROPERTIES TIMEOUT 120)
# RequestClient against a scripted LCM: a repeated earlier answer is never taken for a new one.
add_test(NAME tools.python_request_client
  COMMAND env "PYTHONPATH=${PROJECT_SOURCE_DIR}/tools/python:${CMAKE_BINARY_DIR}/python"
          "${LUCID_PYTHON}" "${CMAKE_CURRENT_SOURCE_DIR}/tools/python/requests_client_test.py")
set_tests_properties(tools.python_request_client PROPERTIES TIMEOUT 60)

# A Python client without the key is refused; with it (an independent MAC) it is obeyed.
add_test(NAME system.python_requests
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/system/python_request_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}"
          "${LUCID_PYTHON}" $<TARGET_FILE:lucid-controller> $<TARGET_FILE:lucid> 17472)
set_tests_properties(system.python_requests PROPERTIES TIMEOUT 120)
# Estimator and controller on two "machines" (network namespaces, a veth link, ttl=1): the loop
# closes and authentication holds across them. Skipped (77) without root or namespaces.
add_test(NAME system.multi_host
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/system/multi_host_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}"
          "${LUCID_PYTHON}" 17700)
set_tests_properties(system.multi_host PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)

# Every lucid subcommand's --help, and its errors on bad use.
add_test(NAME tools.lucid_cli COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/system/lucid_cli_test.sh" $<TARGET_FILE:lucid>)

# lucid plot's sensitivity, sweep and CSV figures, and its errors.
add_test(NAME tools.plot COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/system/plot_test.sh" $<TARGET_FILE:lucid>)
set_tests_properties(tools.plot PROPERTIES TIMEOUT 300)

# scripts/sim: stops everything at the end, and reports a process that dies.
add_test(NAME system.sim_script
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/system/sim_script_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}" 17430)
set_tests_properties(system.sim_script PROPERTIES TIMEOUT 300)

# .clang-format and .clang-tidy are part of the test suite.
# MCU-portable headers include only portable headers (and the checker fails on a bad fixture).
add_test(NAME lint.core_boundary COMMAND "${LUCID_PYTHON}" "${PROJECT_SOURCE_DIR}/scripts/core_boundary.py"
                                          "${PROJECT_SOURCE_DIR}")
add_test(NAME lint.core_boundary_self_test COMMAND "${LUCID_PYTHON}" "${PROJECT_SOURCE_DIR}/scripts/core_boundary.py"
                                                    --self-test)
# docs/parameters.md is `lucid params`: the reference comes from the parameter tables.
add_test(NAME docs.parameters_current
  COMMAND bash -c "diff -u \"$1\" <(\"$0\" params) || { echo 'docs/parameters.md is stale: lucid params > docs/parameters.md'; exit 1; }"
          $<TARGET_FILE:lucid> "${PROJECT_SOURCE_DIR}/docs/parameters.md")
# docs/link-budget.md is `lucid link-budget`: the frame sizes come from the codec.
add_test(NAME docs.link_budget_current
  COMMAND bash -c "diff -u \"$1\" <(\"$0\" link-budget) || { echo 'docs/link-budget.md is stale: lucid link-budget > docs/link-budget.md'; exit 1; }"
          $<TARGET_FILE:lucid> "${PROJECT_SOURCE_DIR}/docs/link-budget.md")
# Thin mains and subcommand files (issue 17): logic lives in the tested libraries.
add_test(NAME lint.thin_mains COMMAND bash "${PROJECT_SOURCE_DIR}/scripts/thin_mains.sh" "${PROJECT_SOURCE_DIR}")
add_test(NAME lint.format COMMAND bash "${PROJECT_SOURCE_DIR}/scripts/lint" format "${CMAKE_BINARY_DIR}")
# clang-tidy is ~20 s of one core per source here, ~2x that on CI (its matchers walk Eigen, fmt
# and CLI11 too): six shards of one core each, so that CTest's -j counts the cores they take and
# a slow machine's shard still ends inside its own timeout (a quarter of the sources once took
# over 900 s there). At nice 19, so that the real-time tests beside them (the loop at 5 kHz on
# two shared cores) get the CPU first: a shard next to the request flood once stalled the
# controller for 120 ms.
set(LUCID_TIDY_SHARDS 6)
foreach(shard RANGE 1 ${LUCID_TIDY_SHARDS})
  add_test(NAME lint.tidy_${shard}
    COMMAND nice -n 19 bash "${PROJECT_SOURCE_DIR}/scripts/lint" tidy "${CMAKE_BINARY_DIR}" "${shard}/${LUCID_TIDY_SHARDS}")
  set_tests_properties(lint.tidy_${shard} PROPERTIES TIMEOUT 1500 PROCESSORS 1)
endforeach()

add_test(NAME system.spy
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/system/spy_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}" 17440)
set_tests_properties(system.spy PROPERTIES TIMEOUT 120)

# The estimator core cross-compiled for the Cortex-M4F, run under QEMU, equals the host float
# build bit for bit (and the double build within 0.05 N); prints instructions per step.
add_test(NAME firmware.qemu_bit_exact
  COMMAND bash "${PROJECT_SOURCE_DIR}/firmware/run_check.sh" "${LUCID_FW_ELF}"
          $<TARGET_FILE:lucid-fw-check-host-float> $<TARGET_FILE:lucid-fw-check-host-double>)
set_tests_properties(firmware.qemu_bit_exact PROPERTIES TIMEOUT 300)
# Touching any core header the firmware includes rebuilds the ELF (on a copy of the sources).
add_test(NAME firmware.elf_tracks_headers
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/firmware/elf_tracks_headers_test.sh" "${PROJECT_SOURCE_DIR}"
          "${CMAKE_BINARY_DIR}/firmware/gen" "${LUCID_EIGEN_INCLUDE}")
set_tests_properties(firmware.elf_tracks_headers PROPERTIES TIMEOUT 300)
# Processor in the loop: the board firmware in QEMU, lockstep with lucid-plant-sim through
# lucid-hw-bridge, equals the host float build bit for bit; its transparency ratio is within 5 %
# of the host loop's.
add_test(NAME firmware.pil_lockstep
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/firmware/pil_lockstep_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}"
          17560)
# Alone: a starved QEMU or bridge (a parallel build) can make the board find its host silent,
# and the run then rightly differs from the replay.
set_tests_properties(firmware.pil_lockstep PROPERTIES TIMEOUT 400 RUN_SERIAL ON)
# The same with the attachment-agnostic estimator on the board (MODEL + CONFIG estimator_model).
add_test(NAME firmware.pil_lockstep_agnostic
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/firmware/pil_lockstep_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}"
          17563 --agnostic)
set_tests_properties(firmware.pil_lockstep_agnostic PROPERTIES TIMEOUT 300 RUN_SERIAL ON)
# The firmware's safety layer in QEMU, driven over its pty: bad CONFIG, a silent host, garbage,
# re-arming only on request.
lucid_gtest(pil_safety_test SOURCES firmware/pil_safety_test.cpp testing/process.cpp
  LIBS lucid::hw_bridge_node lucid::hw_bridge
  DEFINITIONS "LUCID_QEMU_BOARD=\"${PROJECT_SOURCE_DIR}/scripts/qemu-board\"" "LUCID_FW_PIL_ELF=\"${LUCID_FW_PIL_ELF}\""
  # The board's 20 ms heartbeat timeout is real: a test host held up that long by a parallel
  # test faults the board, rightly. So this one runs alone.
  PROPERTIES RUN_SERIAL ON)
add_dependencies(pil_safety_test lucid_fw_check_elf)

# README command 1: scripts/demo --lockstep end to end.
add_test(NAME system.demo
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/system/demo_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}" 17490)
set_tests_properties(system.demo PROPERTIES TIMEOUT 300 RESOURCE_LOCK lucid_build_dir)

# The bench path over the emulated board link: scripts/demo --board emu (ratio <= 0.03, 0 lost).
add_test(NAME system.demo_board
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/system/demo_board_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}" 17542)
# Real time like the bench: alone, so that a neighbour test (clang-tidy on both cores) does not
# starve the emulated board or the bridge into a heartbeat fault.
set_tests_properties(system.demo_board PROPERTIES TIMEOUT 300 RESOURCE_LOCK lucid_build_dir RUN_SERIAL TRUE)

# scripts/sim --board DEVICE (the emulator's link as the device), host-loop mode and --shadow.
add_test(NAME system.board_modes
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/system/board_modes_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}" 17546)
set_tests_properties(system.board_modes PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)

# Ctrl-C during scripts/demo: "interrupted: partial logs in DIR", exit 130, nothing left running.
# Both demo tests run scripts/build on the build directory: never at the same time.
add_test(NAME system.demo_interrupt
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/system/demo_interrupt_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}" 17495)
set_tests_properties(system.demo_interrupt PROPERTIES TIMEOUT 120 RESOURCE_LOCK lucid_build_dir)

# Every benchmark at a tiny size (issue 15), so that none rots: it must end in a well-formed
# RESULT line. `scripts/bench all` runs them full size (docs/PERFORMANCE.md). Not here: rebuild
# (it rebuilds build/ under the running tests), fuzz (sanitized.subset runs it, 4 s a target) and
# all (every bench at full size, about 20 minutes).
# The lock: system.demo may run scripts/build on this build directory.
# ALL_CORES: a sweep that runs on every core (lucid sweep's default --jobs): ctest counts it as
# that many of its -j slots, so no real-time test runs beside it on a starved machine (a
# bridge test beside bench.sensitivity lost 351 frames of its pty link in 1.2 s).
cmake_host_system_information(RESULT lucid_cores QUERY NUMBER_OF_LOGICAL_CORES)
function(lucid_bench_tiny name)
  cmake_parse_arguments(BT "SERIAL;ALL_CORES" "" "ARGS" ${ARGN})
  add_test(NAME bench.${name}
    COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/scripts/bench_tiny_test.sh" "${PROJECT_SOURCE_DIR}" "${CMAKE_BINARY_DIR}"
            ${name} ${BT_ARGS})
  set_tests_properties(bench.${name} PROPERTIES TIMEOUT 300 RESOURCE_LOCK lucid_build_dir)
  if(BT_SERIAL)
    set_tests_properties(bench.${name} PROPERTIES RUN_SERIAL TRUE)
  endif()
  if(BT_ALL_CORES)
    set_tests_properties(bench.${name} PROPERTIES PROCESSORS ${lucid_cores})
  endif()
endfunction()
if(NOT LUCID_SANITIZE)  # lucid-bench-kf-step counts allocations by interposing malloc, which ASan owns
  lucid_bench_tiny(kf-step ARGS --min-time 0.01 --filterpy-steps 300)
endif()
lucid_bench_tiny(sim-speed ARGS --duration 0.2 --min-time 0.01)
lucid_bench_tiny(replay ARGS --duration 0.3 --repeat 1 --port 17640)
lucid_bench_tiny(link ARGS --samples 20)
lucid_bench_tiny(auth ARGS --min-time 0.01)
lucid_bench_tiny(transparency ALL_CORES ARGS --seeds 1 --plant_sim.duration_s 1.5)
lucid_bench_tiny(sensitivity ALL_CORES ARGS --plant_sim.duration_s 1.5)
# Simulated recordings have no dataset KF to compare with, and no rest to tare on.
lucid_bench_tiny(scaling ALL_CORES ARGS --log-lengths 0.2,0.4 --grid-sizes 1,2 --plots @WORK@/plots --port 17646)
lucid_bench_tiny(estimation-ic2d
  ARGS --nan-allowed "(mean|session[0-9]+)_over_anchor|pairs_tared_mean_rmse_n" --sim-recordings 2 4 --sim-duration 4)
# The writer of docs/PERFORMANCE.md on a made-up run (scripts/bench all runs it on a real one).
add_test(NAME bench.performance_report
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/scripts/performance_report_test.sh" "${PROJECT_SOURCE_DIR}" "${LUCID_PYTHON}")
# Real time, and QEMU with the board's heartbeat: alone, as the tests of the same paths (firmware
# also profiled: the block log must name functions, or scripts/fw_profile.py fails).
lucid_bench_tiny(loop SERIAL ARGS --duration 1 --port 17642)
lucid_bench_tiny(firmware SERIAL ARGS --duration 0.02 --port 17644 --profile)
lucid_bench_tiny(soak SERIAL ARGS --duration 8 --warmup 3 --port 17647)
# The board link under load: the normal scheduler's run may lose nothing (no ratio, nan).
lucid_bench_tiny(board-load SERIAL ARGS --nan-allowed fifo_over_normal --busy 1 --runs 1 --duration 1 --port 17663)
# One trial of a process fault, a forged sample, garbage, a flood and a board reset: each must fail safe
# (exit 1 if not).
lucid_bench_tiny(faults SERIAL ARGS --trials 1 --faults kill_controller,clock_forward,garbage,flood_sensor,reset_board,step_clock_forward --port 17648)
