# youbot-grasp: grasp synthesis on a PCD file (contracts). Built when its source exists.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/youbot_grasp.cpp)
  add_executable(youbot_grasp youbot_grasp.cpp)
  set_target_properties(youbot_grasp PROPERTIES OUTPUT_NAME youbot-grasp
                        RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  target_link_libraries(youbot_grasp PRIVATE youbot::perception youbot::hw
                        nlohmann_json::nlohmann_json youbot::warnings)
  # PCD files are read by perception::ParsePcd (pcd_format.cpp), not PCL's io component: PCL
  # 1.13's reader crashes on malformed files (tests/fuzz/fuzz_pcd.cpp fuzzes ours).
endif()

# http-baseline: the minimal Beast server of scripts/bench/http-load.sh (the benchmark's baseline).
add_executable(http_baseline http_baseline.cpp)
set_target_properties(http_baseline PROPERTIES OUTPUT_NAME http-baseline RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(http_baseline PRIVATE Threads::Threads)

# youbot-ros-sim: the simulation on ROS with the youBot driver's topics (docs/ros.md).
add_executable(youbot_ros_sim youbot_ros_sim.cpp)
set_target_properties(youbot_ros_sim PROPERTIES OUTPUT_NAME youbot-ros-sim RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(youbot_ros_sim PRIVATE youbot::hw_ros youbot::hw_sim youbot::warnings)

# youbot-ros-calibrate: the camera mount from the floor, on the robot's ROS topics (docs/ros.md).
add_executable(youbot_ros_calibrate youbot_ros_calibrate.cpp)
set_target_properties(youbot_ros_calibrate PROPERTIES OUTPUT_NAME youbot-ros-calibrate RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(youbot_ros_calibrate PRIVATE youbot::hw_ros youbot::engine youbot::warnings)
