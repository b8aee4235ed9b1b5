# hw: the RobotBackend interface, scene JSON parsing/validation, the ray-cast RGB-D camera and
# proximity rays (shared by the simulation and by tests that need clouds nobody hand-typed).
youbot_library(youbot_hw youbot::hw src/common src/scene src/camera)
target_include_directories(youbot_hw PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(youbot_hw PUBLIC youbot::engine PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(youbot_hw PUBLIC YOUBOT_MODELS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/models")

# hw_sim: Simbody articulated dynamics + FCL contact. Simbody is included only in src/sim.
find_package(Simbody CONFIG REQUIRED)
find_package(fcl REQUIRED)
youbot_library(youbot_hw_sim youbot::hw_sim src/sim)
target_link_libraries(youbot_hw_sim PUBLIC youbot::hw PRIVATE SimTKsimbody SimTKmath SimTKcommon
                                    fcl Threads::Threads)

# hw_ros: ROS 1 (roscpp from Debian). roscpp is included only in src/ros.
youbot_library(youbot_hw_ros youbot::hw_ros src/ros)
target_link_libraries(youbot_hw_ros PUBLIC youbot::hw)
