find_package(GTest REQUIRED)
include(GoogleTest)

# Shared test helpers (tests/support): header-only or .cpp, linked into every suite.
youbot_glob_sources(support_srcs support)
if(support_srcs)
  add_library(youbot_test_support STATIC ${support_srcs})
else()
  add_library(youbot_test_support INTERFACE)
endif()
target_include_directories(youbot_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(youbot_test_support INTERFACE GTest::gtest GTest::gmock)
if(support_srcs)
  target_link_libraries(youbot_test_support PUBLIC youbot::perception youbot::hw GTest::gtest)
endif()

# One gtest executable per folder: tests/<folder>/**/*_test.cpp. SERIAL <gtest filter>: those
# tests run alone (RUN_SERIAL), for tests on the wall clock that a loaded machine would starve.
function(youbot_test_suite name folder label)
  cmake_parse_arguments(PARSE_ARGV 3 arg "" "SERIAL" "")
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  if(NOT srcs)
    return()
  endif()
  add_executable(${name} ${srcs})
  target_link_libraries(${name} PRIVATE youbot_test_support GTest::gtest_main youbot::warnings
                        ${arg_UNPARSED_ARGUMENTS})
  target_compile_definitions(${name} PRIVATE
    YOUBOT_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    YOUBOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    YOUBOT_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(arg_SERIAL)
    gtest_discover_tests(${name} TEST_FILTER "*-${arg_SERIAL}" DISCOVERY_TIMEOUT 60
                         PROPERTIES LABELS ${label})
    gtest_discover_tests(${name} TEST_FILTER "${arg_SERIAL}" DISCOVERY_TIMEOUT 60
                         PROPERTIES LABELS ${label} RUN_SERIAL TRUE)
  else()
    gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

find_package(orocos_kdl QUIET)
youbot_test_suite(engine_tests engine unit youbot::task ${orocos_kdl_LIBRARIES})
if(TARGET engine_tests AND orocos_kdl_FOUND)
  target_include_directories(engine_tests PRIVATE ${orocos_kdl_INCLUDE_DIRS})
endif()
youbot_test_suite(perception_tests perception unit youbot::task youbot::hw)
youbot_test_suite(hw_tests hw integration youbot::hw_sim youbot::hw)
# The server without a backend (HTTP, router, options, persistence: the server process is the
# program): server_lib alone, so neither Simbody nor ROS (checked below). The suites that drive
# a simulation in-process link it.
youbot_test_suite(http_tests http integration youbot::server_lib)
youbot_test_suite(server_tests server integration youbot::server_lib youbot::hw_sim)
add_test(NAME http_tests_link_neither_simbody_nor_ros COMMAND sh -c
  "ldd $<TARGET_FILE:http_tests> | grep -Ei 'simtk|roscpp|rosconsole' && exit 1 || exit 0")
set_tests_properties(http_tests_link_neither_simbody_nor_ros PROPERTIES LABELS unit)

# The layer rule: engine/ never includes I/O, JSON, Simbody, threads or clocks.
add_test(NAME engine_has_no_io_includes COMMAND sh -c
  "! grep -rEn '#include *<(boost/|nlohmann|Simbody|simbody|SimTK|ros/|thread>|chrono>|mutex>|fstream>|iostream>|future>|condition_variable>)' ${PROJECT_SOURCE_DIR}/engine")
set_tests_properties(engine_has_no_io_includes PROPERTIES LABELS unit)

# The headless API suite (tests/api, Node's test runner) against a live youbot-server built here;
# the same suite runs in docker compose against the server container (YOUBOT_URL).
find_program(NODE_EXECUTABLE node)
if(NOT NODE_EXECUTABLE)
  # The API, docker and browser suites need Node (scripts/deps.sh installs it): without it they
  # would silently not exist, so a test stands in for them and fails, saying so.
  add_test(NAME node_suites_need_node
           COMMAND sh -c "echo 'node not found: api_suite, docker_files_in_sync and web_suite cannot run (scripts/deps.sh installs nodejs)' >&2; exit 1")
  set_tests_properties(node_suites_need_node PROPERTIES LABELS integration)
endif()
if(NODE_EXECUTABLE)
  add_test(NAME api_suite COMMAND ${NODE_EXECUTABLE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/api/
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(api_suite PROPERTIES LABELS integration
    ENVIRONMENT "YOUBOT_SERVER_BIN=${PROJECT_BINARY_DIR}/bin/youbot-server")
  # The same suite as the compose test runs it: every file against one shared server.
  add_test(NAME api_suite_shared_server
           COMMAND sh ${PROJECT_SOURCE_DIR}/docker/api-tests-shared.sh ${PROJECT_BINARY_DIR}/bin/youbot-server
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(api_suite_shared_server PROPERTIES LABELS integration TIMEOUT 600)
endif()

# docker/: the Dockerfiles and the compose file stay in sync with scripts/deps.sh and
# scripts/build.sh, the server's options and env names, the API harness, and pass dockerfilelint;
# scripts/deps.sh --runtime covers the server's shared libraries. Builds no image (README, Docker).
if(NODE_EXECUTABLE)
  add_test(NAME docker_files_in_sync
           COMMAND ${NODE_EXECUTABLE} ${PROJECT_SOURCE_DIR}/docker/check-sync.mjs ${PROJECT_BINARY_DIR}/bin/youbot-server
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(docker_files_in_sync PROPERTIES LABELS unit)
endif()

# The dashboard in a real browser (tests/web, Playwright + Debian's Chromium) against a live
# youbot-server built here; screenshots in tests/artifacts/web/.
if(NODE_EXECUTABLE)
  add_test(NAME web_suite COMMAND ${NODE_EXECUTABLE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/web/
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(web_suite PROPERTIES LABELS integration TIMEOUT 600
    ENVIRONMENT "YOUBOT_SERVER_BIN=${PROJECT_BINARY_DIR}/bin/youbot-server")
endif()

# tests/ros: the ROS backend. Unit tests of the driver's conventions and of our brics_actuator
# messages (MD5 sums against genmsg and the real package), and integration tests over a real
# rosmaster (Debian's) with youbot-ros-sim standing in for the youBot (docs/ros.md). The whole
# tasks over ROS run on the wall clock (/clock at real time): alone, as on the robot's own
# computer (beside the browser suite on 2 cores, one missed its first grasp in a CI run).
find_package(PkgConfig REQUIRED)
pkg_check_modules(TEST_ROSCPP REQUIRED IMPORTED_TARGET roscpp)
youbot_test_suite(ros_tests ros integration youbot::hw_ros youbot::server_lib PkgConfig::TEST_ROSCPP
                  SERIAL "RosServer.*")
if(TARGET ros_tests)
  target_include_directories(ros_tests PRIVATE ${PROJECT_SOURCE_DIR}/hw/src/ros ${YOUBOT_ROS_MSG_INCLUDE_DIR})
  add_dependencies(ros_tests youbot_server youbot_ros_sim youbot_ros_calibrate)
endif()

# ---------------------------------------------------------------------------------------------
# Fuzzing (tests/fuzz, docs/fuzzing.md). One ctest per libFuzzer target tests/fuzz/fuzz_*.cpp:
# `scripts/fuzz.sh run TARGET 60` fuzzes it for 60 s from a copy of tests/fuzz/corpus/TARGET and
# fails on any finding, and when build-fuzz/bin/TARGET is missing (no silent skip). The targets
# are built apart, with clang and sanitizers, by `scripts/fuzz.sh build` (scripts/test.sh runs
# it after the main build). A new fuzz_*.cpp is registered here by itself.
file(GLOB youbot_fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_*.cpp)
foreach(fuzz_source IN LISTS youbot_fuzz_sources)
  get_filename_component(fuzz_target ${fuzz_source} NAME_WE)
  add_test(NAME ${fuzz_target} COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh run ${fuzz_target} 60
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${fuzz_target} PROPERTIES LABELS fuzz TIMEOUT 240 PROCESSORS 1)
endforeach()
