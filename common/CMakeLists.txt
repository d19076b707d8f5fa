# SPDX-License-Identifier: MIT
# Host runtime shared by every lucid executable: parameter tables and the strict TOML reader
# (toml++), the bench's physical parameters, the bus seam
# (LCM, and the in-memory FakeBus), checked file output, logging, signals. Not for the MCU:
# the portable cores live in core/ and the packages' include/ folders.
add_library(lucid_common STATIC src/params.cpp src/bench_params.cpp src/toml_reader.cpp src/bus.cpp src/process.cpp src/file_io.cpp
                         src/realtime.cpp src/request_auth.cpp)
add_library(lucid::common ALIAS lucid_common)
target_include_directories(lucid_common PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(lucid_common
  PUBLIC lucid::core PkgConfig::LCM CLI11::CLI11 spdlog::spdlog Threads::Threads
  PRIVATE tomlplusplus::tomlplusplus PkgConfig::SODIUM lucid::build_flags)

# scripts/bench auth: what authenticating a request costs (Google Benchmark).
find_package(benchmark REQUIRED)
add_executable(lucid-bench-auth bench/request_auth_bench.cpp)
target_link_libraries(lucid-bench-auth PRIVATE lucid::common lucid::lcmtypes benchmark::benchmark lucid::build_flags)
