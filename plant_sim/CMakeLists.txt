# SPDX-License-Identifier: MIT
# Plant core: header-only, allocation-free on the tick path.
add_library(lucid_plant_sim INTERFACE)
add_library(lucid::plant_sim ALIAS lucid_plant_sim)
target_include_directories(lucid_plant_sim INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(lucid_plant_sim INTERFACE lucid::core)

# The [sensors], [human_force] and [plant_sim] parameter tables.
add_library(lucid_plant_sim_params STATIC src/params.cpp)
add_library(lucid::plant_sim_params ALIAS lucid_plant_sim_params)
target_include_directories(lucid_plant_sim_params PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/host/include")
target_link_libraries(lucid_plant_sim_params PUBLIC lucid::common PRIVATE lucid::build_flags)

add_library(lucid_plant_sim_setup STATIC src/sim_setup.cpp)
add_library(lucid::plant_sim_setup ALIAS lucid_plant_sim_setup)
# Host-only headers (the sensor model with its RNG, the simulation, config and LCM wiring).
target_include_directories(lucid_plant_sim_setup PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/host/include")
# lucid::estimator for its expm (the exact tick of a linear plant, exact_tick.hpp).
target_link_libraries(lucid_plant_sim_setup PUBLIC lucid::plant_sim lucid::estimator lucid::config PRIVATE lucid::build_flags)

# The process as a node on the bus seam (host only: LCM types).
add_library(lucid_plant_sim_node STATIC node/src/plant_node.cpp)
add_library(lucid::plant_sim_node ALIAS lucid_plant_sim_node)
target_include_directories(lucid_plant_sim_node PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/node/include")
target_link_libraries(lucid_plant_sim_node PUBLIC lucid::plant_sim_setup lucid::config lucid::lcmtypes lucid::analysis
                      PRIVATE nlohmann_json::nlohmann_json lucid::build_flags)

add_executable(lucid-plant-sim src/plant_sim_main.cpp)
target_link_libraries(lucid-plant-sim PRIVATE lucid::plant_sim_node lucid::build_flags)
