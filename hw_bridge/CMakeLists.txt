# SPDX-License-Identifier: MIT
# The board link. include/lucid/link/ is the protocol codec (COBS, CRC-32C, the frames):
# portable and header-only, the same code in the interface board's firmware and in the host's
# lucid-hw-bridge.
add_library(lucid_link INTERFACE)
add_library(lucid::link ALIAS lucid_link)
target_include_directories(lucid_link INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
# include/lucid/board/: what the board does with the frames (portable too), on the cores.
target_link_libraries(lucid_link INTERFACE lucid::controller lucid::core lucid::estimator)

# The [board] parameter table (host: lucid::config gathers every package's).
add_library(lucid_hw_bridge_params STATIC src/params.cpp)
add_library(lucid::hw_bridge_params ALIAS lucid_hw_bridge_params)
target_include_directories(lucid_hw_bridge_params PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/host/include")
target_link_libraries(lucid_hw_bridge_params PUBLIC lucid::common PRIVATE lucid::build_flags)

# Host side of the link: the CONFIG of a lucid configuration (lucid-hw-bridge will build on it).
add_library(lucid_hw_bridge STATIC src/config_payload.cpp)
add_library(lucid::hw_bridge ALIAS lucid_hw_bridge)
target_include_directories(lucid_hw_bridge PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/host/include")
target_link_libraries(lucid_hw_bridge PUBLIC lucid::config lucid::link PRIVATE lucid::estimator_setup lucid::controller_setup lucid::build_flags)

# lucid-hw-bridge: the node (the link state machine, LCM publishing) and its main.
add_library(lucid_hw_bridge_node STATIC src/serial_port.cpp node/src/bridge_node.cpp)
add_library(lucid::hw_bridge_node ALIAS lucid_hw_bridge_node)
target_include_directories(lucid_hw_bridge_node PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/node/include")
target_link_libraries(lucid_hw_bridge_node PUBLIC lucid::hw_bridge lucid::lcmtypes lucid::common
  PRIVATE nlohmann_json::nlohmann_json lucid::build_flags)
add_executable(lucid-hw-bridge src/hw_bridge_main.cpp)
target_link_libraries(lucid-hw-bridge PRIVATE lucid::hw_bridge_node lucid::config
  lucid::build_flags)

# lucid-board-emu: the board's loop (BoardLoop, float) around the simulated bench, behind a pty.
add_library(lucid_board_emu STATIC emu/src/board_emu.cpp)
add_library(lucid::board_emu ALIAS lucid_board_emu)
target_include_directories(lucid_board_emu PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/emu/include")
target_link_libraries(lucid_board_emu PUBLIC lucid::link lucid::plant_sim_setup lucid::analysis lucid::lcmtypes
  lucid::common lucid::config PRIVATE util nlohmann_json::nlohmann_json lucid::build_flags)
add_executable(lucid-board-emu emu/src/board_emu_main.cpp)
target_link_libraries(lucid-board-emu PRIVATE lucid::board_emu lucid::build_flags)

# scripts/bench link: the codec's frames/s (Google Benchmark) and the emulator's round trip.
find_package(benchmark REQUIRED)
add_executable(lucid-bench-link bench/link_bench.cpp)
target_link_libraries(lucid-bench-link PRIVATE lucid::board_emu lucid::hw_bridge_node benchmark::benchmark
  lucid::build_flags)
