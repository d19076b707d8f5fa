# SPDX-License-Identifier: MIT
# Fuzz targets: one LLVMFuzzerTestOneInput per reader of outside input. Each builds twice:
#  - lucid-fuzz-TARGET: libFuzzer with ASan + UBSan, in a clang tree configured with
#    -DLUCID_FUZZ=ON (scripts/fuzz makes it in build-fuzz/; `scripts/bench fuzz` runs it long);
#  - lucid-fuzz-replay-TARGET: the same target under a plain main() in this build, which the
#    fuzz.replay.TARGET tests run over the seed corpus and every crash found (regressions/).
set(lucid_fuzz_targets csv config log_reader lcm_schema link_frame)
set(lucid_fuzz_libs_csv lucid::logio)
set(lucid_fuzz_libs_config lucid::config)
set(lucid_fuzz_libs_log_reader lucid::logio)
set(lucid_fuzz_libs_lcm_schema lucid::logio)
set(lucid_fuzz_libs_link_frame lucid::link)

# The binary seeds (logs, messages, board frames), written by the code that writes real ones.
add_executable(lucid-fuzz-seeds seeds_main.cpp)
target_link_libraries(lucid-fuzz-seeds PRIVATE lucid::logio lucid::lcmtypes lucid::link lucid::build_flags)

if(LUCID_FUZZ)
  set(fuzzers)
  foreach(t IN LISTS lucid_fuzz_targets)
    add_executable(lucid-fuzz-${t} ${t}_fuzz.cpp)
    target_include_directories(lucid-fuzz-${t} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
    target_link_libraries(lucid-fuzz-${t} PRIVATE ${lucid_fuzz_libs_${t}} lucid::build_flags)
    target_link_options(lucid-fuzz-${t} PRIVATE -fsanitize=fuzzer)
    list(APPEND fuzzers lucid-fuzz-${t})
  endforeach()
  add_custom_target(lucid_fuzzers DEPENDS ${fuzzers} lucid-fuzz-seeds)
endif()

if(BUILD_TESTING)
  set(seeds "${CMAKE_CURRENT_BINARY_DIR}/seeds")
  add_test(NAME fuzz.seeds COMMAND lucid-fuzz-seeds "${seeds}")
  set_tests_properties(fuzz.seeds PROPERTIES FIXTURES_SETUP fuzz_seeds)
  set(inputs_csv "${CMAKE_CURRENT_SOURCE_DIR}/corpus/csv")
  set(inputs_config "${CMAKE_CURRENT_SOURCE_DIR}/corpus/config" "${PROJECT_SOURCE_DIR}/config/bench.toml")
  set(inputs_log_reader "${seeds}/log_reader")
  set(inputs_lcm_schema "${seeds}/lcm_schema")
  set(inputs_link_frame "${seeds}/link_frame")
  foreach(t IN LISTS lucid_fuzz_targets)
    add_executable(lucid-fuzz-replay-${t} ${t}_fuzz.cpp replay_main.cpp)
    target_include_directories(lucid-fuzz-replay-${t} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
    target_link_libraries(lucid-fuzz-replay-${t} PRIVATE ${lucid_fuzz_libs_${t}} lucid::build_flags)
    add_test(NAME fuzz.replay.${t}
             COMMAND lucid-fuzz-replay-${t} ${inputs_${t}} "${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t}")
    set_tests_properties(fuzz.replay.${t} PROPERTIES FIXTURES_REQUIRED fuzz_seeds TIMEOUT 120)
  endforeach()
  # The sanitized subset (clang-14, ASan + UBSan; skipped, never passed, without it): the
  # portable cores' unit tests (the firmware's code), then libFuzzer on every target for a few
  # seconds, in one clang tree. The whole suite under ASan + UBSan is `scripts/test --sanitize`.
  if(NOT LUCID_FUZZ)
    add_test(NAME sanitized.subset
             COMMAND nice -n 19 bash "${PROJECT_SOURCE_DIR}/scripts/fuzz" --seconds 4 --fresh --unit-tests core_test,link_test
                     --build "${CMAKE_BINARY_DIR}/fuzz-tree" --out "${CMAKE_BINARY_DIR}/fuzz-ctest")
    set_tests_properties(sanitized.subset PROPERTIES TIMEOUT 1500 SKIP_RETURN_CODE 77)
  endif()
endif()
