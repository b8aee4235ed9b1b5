# core: types, frames, errors, scene geometry. Eigen + tl::expected only.
add_library(youbot_core INTERFACE)
add_library(youbot::core ALIAS youbot_core)
target_include_directories(youbot_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(youbot_core INTERFACE Eigen3::Eigen tl::expected)

# engine: kinematics, redundancy, navigation, calibration, dynamics. Pure maths: no I/O
# library, no threads, no clocks (tests/CMakeLists.txt greps for them).
youbot_library(youbot_engine youbot::engine
  src/kinematics src/redundancy src/navigation src/calibration src/dynamics)
target_link_libraries(youbot_engine PUBLIC youbot::core)

# perception: the only engine target that sees PCL and OpenCV.
# Debian 12: PCL pulls in VTK, whose targets name MPI::MPI_C without finding it.
find_package(MPI QUIET COMPONENTS C)
find_package(PCL 1.12 REQUIRED COMPONENTS common kdtree search features filters surface
             registration segmentation sample_consensus)
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
youbot_library(youbot_perception youbot::perception src/perception src/grasp src/place)
target_include_directories(youbot_perception SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_compile_definitions(youbot_perception PUBLIC ${PCL_DEFINITIONS})
target_link_libraries(youbot_perception PUBLIC youbot::engine ${PCL_LIBRARIES}
                                        PRIVATE ${OpenCV_LIBS})

# task: the pick-and-place machine (seed 6.1's chart), its motion planning, and the answers to
# its perception and planning requests (looks, merged views, grasp synthesis through a
# GraspSynthesiser, placing, place attempts, verification). Pure, like the rest of engine/: the
# server decides where and when an answer is computed.
youbot_library(youbot_task youbot::task src/task)
target_link_libraries(youbot_task PUBLIC youbot::perception)
