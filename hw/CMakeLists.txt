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

# hw_ros: ROS 1 (roscpp from Debian). roscpp is included only in src/ros. Debian ships no
# brics_actuator, so its messages are src/ros/msg/*.msg, turned into C++ headers at build time by
# Debian's gencpp (the same generator catkin runs); tests/ros checks their MD5 sums (docs/ros.md).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ROSCPP REQUIRED IMPORTED_TARGET roscpp)
find_program(YOUBOT_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)  # genmsg is Debian's
set(YOUBOT_GENCPP /usr/lib/gencpp/gen_cpp.py)
set(brics_msg_dir ${CMAKE_CURRENT_SOURCE_DIR}/src/ros/msg)
set(brics_out ${CMAKE_CURRENT_BINARY_DIR}/ros_msgs/brics_actuator)
set(brics_headers)
set(brics_msgs Poison JointValue JointPositions JointVelocities)
list(TRANSFORM brics_msgs PREPEND ${brics_msg_dir}/ OUTPUT_VARIABLE brics_msg_files)
list(TRANSFORM brics_msg_files APPEND .msg)
foreach(msg ${brics_msgs})
  add_custom_command(OUTPUT ${brics_out}/${msg}.h
    COMMAND ${YOUBOT_SYSTEM_PYTHON} ${YOUBOT_GENCPP} ${brics_msg_dir}/${msg}.msg -p brics_actuator
            -o ${brics_out} -e /usr/share/gencpp -I brics_actuator:${brics_msg_dir}
    DEPENDS ${brics_msg_files}  # a message embeds (and hashes) the ones it uses
    COMMENT "gencpp brics_actuator/${msg}")
  list(APPEND brics_headers ${brics_out}/${msg}.h)
endforeach()
add_custom_target(youbot_brics_actuator_msgs DEPENDS ${brics_headers})
youbot_library(youbot_hw_ros youbot::hw_ros src/ros)
add_dependencies(youbot_hw_ros youbot_brics_actuator_msgs)
target_include_directories(youbot_hw_ros PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/ros_msgs)
target_link_libraries(youbot_hw_ros PUBLIC youbot::hw PRIVATE PkgConfig::ROSCPP Threads::Threads)
target_compile_definitions(youbot_hw_ros PUBLIC YOUBOT_BRICS_MSG_DIR="${brics_msg_dir}"
                           YOUBOT_SYSTEM_PYTHON="${YOUBOT_SYSTEM_PYTHON}")
set(YOUBOT_ROS_MSG_INCLUDE_DIR ${CMAKE_CURRENT_BINARY_DIR}/ros_msgs CACHE INTERNAL "")
