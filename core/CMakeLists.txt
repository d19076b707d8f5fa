# SPDX-License-Identifier: MIT
# The MCU-portable cores every package shares: sensor and status bits, spring shapes, the
# stream guard, the command gate, the lockstep protocol, sequence tracking. Header-only, no
# heap, no exceptions, no I/O; they include only <c...> headers, a few heap-free standard
# headers and each other (scripts/core_boundary.py, CTest lint.core_boundary).
add_library(lucid_core INTERFACE)
add_library(lucid::core ALIAS lucid_core)
target_include_directories(lucid_core INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
