# SPDX-License-Identifier: MIT
# The board link. include/lucid/link/ is the protocol codec (COBS, CRC-32C, the frames):
# portable and header-only, the same code in the interface board's firmware and in the host's
# lucid-hw-bridge.
add_library(lucid_link INTERFACE)
add_library(lucid::link ALIAS lucid_link)
target_include_directories(lucid_link INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
# include/lucid/board/: what the board does with the frames (portable too), on the cores.
target_link_libraries(lucid_link INTERFACE lucid::controller lucid::core)

# The [board] parameter table (host: lucid::config gathers every package's).
add_library(lucid_hw_bridge_params STATIC src/params.cpp)
add_library(lucid::hw_bridge_params ALIAS lucid_hw_bridge_params)
target_include_directories(lucid_hw_bridge_params PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/host/include")
target_link_libraries(lucid_hw_bridge_params PUBLIC lucid::common PRIVATE lucid::build_flags)

# Host side of the link: the CONFIG of a lucid configuration (lucid-hw-bridge will build on it).
add_library(lucid_hw_bridge STATIC src/config_payload.cpp)
add_library(lucid::hw_bridge ALIAS lucid_hw_bridge)
target_include_directories(lucid_hw_bridge PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/host/include")
target_link_libraries(lucid_hw_bridge PUBLIC lucid::config lucid::link PRIVATE lucid::build_flags)
