# libFuzzer targets (docs/fuzzing.md). Configured on their own by `scripts/fuzz.sh build`
# (-DYOUBOT_FUZZ=ON, Debian's clang, into build-fuzz/): the top-level CMakeLists.txt then descends
# only here, so no PCL, OpenCV or Simbody source is compiled, and only the sources a target
# fuzzes get -fsanitize=fuzzer-no-link,address,undefined. ctest runs each target for 60 s
# (tests/CMakeLists.txt registers one test per tests/fuzz/fuzz_*.cpp).
#
# Adding a target fuzz_foo:
#   1. tests/fuzz/fuzz_foo.cpp defines `extern "C" int LLVMFuzzerTestOneInput(const uint8_t*,
#      size_t)`: call the function under test, abort() on a broken invariant, return 0.
#   2. Below: youbot_fuzz_target(fuzz_foo SOURCES <the .cpp files it needs> [LIBS <libraries>]
#      [INCLUDES <include dirs>] [DEFINITIONS <NAME=value>]). youbot/core headers (Eigen,
#      tl::expected) are always there; nlohmann_json::nlohmann_json and Boost headers
#      (Boost::headers, for Beast) are found already.
#   3. Seeds in tests/fuzz/corpus/fuzz_foo/ (a few small valid and broken inputs), optionally a
#      libFuzzer dictionary tests/fuzz/fuzz_foo.dict.
#   4. `scripts/fuzz.sh build && scripts/fuzz.sh run fuzz_foo 60`; ctest picks it up by itself.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "YOUBOT_FUZZ needs clang (libFuzzer): configure with scripts/fuzz.sh build")
endif()
find_package(Boost 1.74 REQUIRED)

set(src ${PROJECT_SOURCE_DIR})

# youbot/core (engine/include): header-only, Eigen + tl::expected.
add_library(youbot_fuzz_core INTERFACE)
target_include_directories(youbot_fuzz_core INTERFACE ${src}/engine/include)
target_link_libraries(youbot_fuzz_core INTERFACE Eigen3::Eigen tl::expected)

# -O1 -g with assertions on (CMAKE_BUILD_TYPE Debug: no NDEBUG), so that Eigen's and nlohmann's
# asserts are findings too; undefined behaviour aborts rather than warns.
set(YOUBOT_FUZZ_COMPILE_OPTIONS -O1 -g -fno-omit-frame-pointer
    -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
set(YOUBOT_FUZZ_LINK_OPTIONS -fsanitize=fuzzer,address,undefined)

# youbot_fuzz_target(NAME SOURCES src... [LIBS lib...] [INCLUDES dir...] [DEFINITIONS def...]):
# the executable build-fuzz/bin/NAME from tests/fuzz/NAME.cpp and the sources under test.
function(youbot_fuzz_target name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "SOURCES;LIBS;INCLUDES;DEFINITIONS")
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp ${arg_SOURCES})
  target_compile_options(${name} PRIVATE ${YOUBOT_FUZZ_COMPILE_OPTIONS})
  target_link_options(${name} PRIVATE ${YOUBOT_FUZZ_LINK_OPTIONS})
  target_include_directories(${name} PRIVATE ${arg_INCLUDES})
  target_compile_definitions(${name} PRIVATE ${arg_DEFINITIONS})
  target_link_libraries(${name} PRIVATE youbot_fuzz_core youbot::warnings ${arg_LIBS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endfunction()

# hw::ParseScene: every source of hw/src/scene (the validator and its overlap tests).
file(GLOB scene_srcs CONFIGURE_DEPENDS ${src}/hw/src/scene/*.cpp)
youbot_fuzz_target(fuzz_scene SOURCES ${scene_srcs}
  INCLUDES ${src}/hw/include LIBS nlohmann_json::nlohmann_json
  DEFINITIONS YOUBOT_MODELS_DIR="${src}/hw/models")

# perception::ParsePcd: the PCD reader of youbot-grasp (pure; no PCL).
youbot_fuzz_target(fuzz_pcd SOURCES ${src}/engine/src/perception/pcd_format.cpp)

# The HTTP request path (HttpServer::AnswerBytes): parser, framing, Host/Origin, auth, router,
# codec, static files, with the kinematics routes (their handlers read every kind of body field).
set(server_src ${src}/server/src)
youbot_fuzz_target(fuzz_http
  SOURCES ${server_src}/net/http_server.cpp ${server_src}/api/router.cpp ${server_src}/api/codec.cpp
          ${server_src}/api/auth.cpp ${server_src}/api/error_response.cpp
          ${server_src}/api/kinematics_handlers.cpp
          ${src}/engine/src/kinematics/youbot_kinematics.cpp
          ${src}/engine/src/redundancy/redundancy_resolution.cpp
  INCLUDES ${src}/server/include ${src}/hw/include
  LIBS nlohmann_json::nlohmann_json Boost::headers Threads::Threads
  DEFINITIONS YOUBOT_WEB_DIR="${src}/web")

# The stream's client-message handler (HandleStreamMessage).
youbot_fuzz_target(fuzz_stream
  SOURCES ${server_src}/net/websocket_session.cpp ${server_src}/api/codec.cpp ${server_src}/api/error_response.cpp
  INCLUDES ${src}/server/include ${src}/hw/include
  LIBS nlohmann_json::nlohmann_json Boost::headers Threads::Threads)
