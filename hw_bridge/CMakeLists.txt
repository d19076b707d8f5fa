# SPDX-License-Identifier: MIT
# The board link. include/lucid/link/ is the protocol codec (COBS, CRC-32C, the frames):
# portable and header-only, the same code in the interface board's firmware and in the host's
# lucid-hw-bridge.
add_library(lucid_link INTERFACE)
add_library(lucid::link ALIAS lucid_link)
target_include_directories(lucid_link INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
