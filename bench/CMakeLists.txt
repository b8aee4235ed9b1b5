find_package(benchmark REQUIRED)
find_package(orocos_kdl QUIET)
youbot_glob_sources(bench_srcs ${CMAKE_CURRENT_SOURCE_DIR})
if(bench_srcs)
  add_executable(youbot_bench ${bench_srcs})
  set_target_properties(youbot_bench PROPERTIES OUTPUT_NAME youbot-bench
                        RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  target_include_directories(youbot_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests
                             ${orocos_kdl_INCLUDE_DIRS})
  target_link_libraries(youbot_bench PRIVATE youbot::perception youbot::hw_sim youbot::hw youbot::server_lib
                        benchmark::benchmark benchmark::benchmark_main ${orocos_kdl_LIBRARIES}
                        nlohmann_json::nlohmann_json)
  target_compile_definitions(youbot_bench PRIVATE YOUBOT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
endif()
