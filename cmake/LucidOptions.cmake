# SPDX-License-Identifier: MIT
# Warning and sanitizer flags as an INTERFACE target that lucid's own targets link, so no
# global flags leak into anything else.
add_library(lucid_build_flags INTERFACE)
add_library(lucid::build_flags ALIAS lucid_build_flags)
target_compile_options(lucid_build_flags INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wnon-virtual-dtor
  -Wold-style-cast -Wcast-align -Woverloaded-virtual -Wnull-dereference -Wdouble-promotion
  -Wformat=2 -Wimplicit-fallthrough)
if(LUCID_STRICT)
  target_compile_options(lucid_build_flags INTERFACE -Werror)
endif()
if(LUCID_SANITIZE)
  # UBSan's vptr check misfires on every typed LCM callback with GCC 12 (a compiler bug).
  target_compile_options(lucid_build_flags INTERFACE
    -fsanitize=address,undefined -fno-sanitize=vptr -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(lucid_build_flags INTERFACE -fsanitize=address,undefined -fno-sanitize=vptr)
endif()
if(LUCID_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "LUCID_FUZZ needs clang (libFuzzer): configure with CXX=clang++-14 (scripts/fuzz does)")
  endif()
  # Coverage for libFuzzer on everything lucid compiles; the fuzzers link -fsanitize=fuzzer.
  target_compile_options(lucid_build_flags INTERFACE
    -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(lucid_build_flags INTERFACE -fsanitize=address,undefined)
endif()
