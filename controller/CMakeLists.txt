# SPDX-License-Identifier: MIT
# Portable core (control law, supervisor): header-only, no heap (also built for the Cortex-M4F).
add_library(lucid_controller INTERFACE)
add_library(lucid::controller ALIAS lucid_controller)
target_include_directories(lucid_controller INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(lucid_controller INTERFACE lucid::core)

# Host side: stability analysis, tuning and wiring from lucid's config.
# The [controller] parameter table.
add_library(lucid_controller_params STATIC src/params.cpp)
add_library(lucid::controller_params ALIAS lucid_controller_params)
target_include_directories(lucid_controller_params PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/host/include")
target_link_libraries(lucid_controller_params PUBLIC lucid::common PRIVATE lucid::build_flags)

add_library(lucid_controller_setup STATIC src/stability.cpp src/setup.cpp)
add_library(lucid::controller_setup ALIAS lucid_controller_setup)
# Host-only headers (config, stability analysis, LCM message conversion) live in host/include.
target_include_directories(lucid_controller_setup PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/host/include")
target_link_libraries(lucid_controller_setup PUBLIC lucid::controller lucid::estimator lucid::config
                      PRIVATE lucid::build_flags)

# The process as a node on the bus seam (host only: LCM types, the request thread).
find_package(Threads REQUIRED)
add_library(lucid_controller_node STATIC node/src/estimate_pairing.cpp node/src/controller_node.cpp
                                         node/src/request_intake.cpp)
add_library(lucid::controller_node ALIAS lucid_controller_node)
target_include_directories(lucid_controller_node PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/node/include")
target_link_libraries(lucid_controller_node PUBLIC lucid::controller_setup lucid::config lucid::lcmtypes
                      Threads::Threads PRIVATE nlohmann_json::nlohmann_json lucid::build_flags)

add_executable(lucid-controller src/controller_main.cpp)
target_link_libraries(lucid-controller PRIVATE lucid::controller_node lucid::build_flags)

# lucid-node: estimator and controller composed in one process (ComposedNode).
add_library(lucid_composed_node STATIC node/src/composed_node.cpp)
add_library(lucid::composed_node ALIAS lucid_composed_node)
target_link_libraries(lucid_composed_node PUBLIC lucid::controller_node lucid::estimator_node PRIVATE lucid::build_flags)
add_executable(lucid-node src/node_main.cpp)
target_link_libraries(lucid-node PRIVATE lucid::composed_node lucid::build_flags)
