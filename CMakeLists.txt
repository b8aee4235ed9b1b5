cmake_minimum_required(VERSION 3.22)
project(youbot VERSION 0.1.0 LANGUAGES C CXX)  # C: for find_package(MPI), which VTK (via PCL) needs

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)  # Debian's Simbody 3.7 headers do not compile as C++20
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(YOUBOT_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
if(YOUBOT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # Eigen assumes glibc's 16-byte-aligned malloc except under ASan (Eigen/src/Core/util/Memory.h
  # checks __SANITIZE_ADDRESS__) and then offsets its aligned blocks by hand; Debian's PCL was
  # built without ASan and frees them with plain free() (a false "bad-free" in pcl::ConvexHull).
  # ASan's malloc is 16-byte aligned too, so the assumption holds: keep both sides alike.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

add_library(youbot_warnings INTERFACE)
add_library(youbot::warnings ALIAS youbot_warnings)
target_compile_options(youbot_warnings INTERFACE -Wall -Wextra -Werror=switch)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(tl-expected CONFIG REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)

include(cmake/YoubotHelpers.cmake)

# libFuzzer targets only (clang; scripts/fuzz.sh build configures build-fuzz/ with it): none of
# the project's libraries, so the sanitized build stays small (tests/fuzz/CMakeLists.txt).
option(YOUBOT_FUZZ "Build only the fuzz targets of tests/fuzz" OFF)
if(YOUBOT_FUZZ)
  add_subdirectory(tests/fuzz)
  return()
endif()

add_subdirectory(engine)
add_subdirectory(hw)
add_subdirectory(server)
add_subdirectory(tools)

option(YOUBOT_BUILD_TESTS "Build tests and benchmarks" ON)
if(YOUBOT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(bench)
endif()
