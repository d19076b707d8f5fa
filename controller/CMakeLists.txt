# SPDX-License-Identifier: MIT
# Portable control-law core: header-only, no heap (also built for the Cortex-M4F).
add_library(lucid_controller INTERFACE)
add_library(lucid::controller ALIAS lucid_controller)
target_include_directories(lucid_controller INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")

add_executable(lucid-controller src/controller_main.cpp)
target_link_libraries(lucid-controller PRIVATE lucid::controller lucid::common lucid::lcmtypes lucid::build_flags)
