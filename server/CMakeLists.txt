youbot_library(youbot_server_lib youbot::server_lib src/api src/runtime src/net)
target_include_directories(youbot_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(SQLite3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)  # camera images: JPEG/PNG codecs
target_link_libraries(youbot_server_lib
  PUBLIC youbot::task youbot::hw nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE SQLite::SQLite3 ${OpenCV_LIBS})
target_compile_definitions(youbot_server_lib PUBLIC
  YOUBOT_VERSION="${PROJECT_VERSION}" YOUBOT_WEB_DIR="${PROJECT_SOURCE_DIR}/web")

add_executable(youbot_server src/main.cpp)
set_target_properties(youbot_server PROPERTIES OUTPUT_NAME youbot-server
                      RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
# The backends: only the program links them (the server library, and its HTTP and API tests, see
# neither Simbody nor ROS: the backend comes from the registry, sim-only routes through
# hw::SceneControl).
target_link_libraries(youbot_server PRIVATE youbot::server_lib youbot::hw_sim youbot::hw_ros youbot::warnings)
