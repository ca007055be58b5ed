cmake_minimum_required(VERSION 3.25)
project(rttloc VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(RTTLOC_BUILD_TESTS "Build the unit and integration tests" ON)
option(RTTLOC_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(RTTLOC_WERROR "Treat warnings as errors" OFF)
option(RTTLOC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)

# Warnings and sanitizers apply to our targets only.
add_library(rttloc_flags INTERFACE)
target_compile_options(rttloc_flags INTERFACE -Wall -Wextra -Wshadow -Wnon-virtual-dtor)
if(RTTLOC_WERROR)
  target_compile_options(rttloc_flags INTERFACE -Werror)
endif()
if(RTTLOC_SANITIZE)
  target_compile_options(rttloc_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                                -fno-sanitize-recover=undefined)
  target_link_options(rttloc_flags INTERFACE -fsanitize=address,undefined)
endif()

# core/: the domain. Pure C++20 + Eigen + nlohmann-json; it cannot see libnl, libsystemd or inih.
add_library(rttloc_core STATIC
  core/band.cpp
  core/evaluation.cpp
  core/file_io.cpp
  core/json_reader.cpp
  core/mac.cpp
  core/multilateration.cpp
  core/observation_model.cpp
  core/offsets.cpp
  core/ranging.cpp
  core/replay.cpp
  core/result.cpp
  core/site.cpp
  core/svg_map.cpp
)
add_library(rttloc::core ALIAS rttloc_core)
target_include_directories(rttloc_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rttloc_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                                  PRIVATE rttloc_flags)

# daemon/: the programs.
add_executable(rttloc
  daemon/rttloc_calibrate.cpp
  daemon/rttloc_evaluate.cpp
  daemon/rttloc_import.cpp
  daemon/rttloc_main.cpp
  daemon/rttloc_render.cpp
  daemon/rttloc_simulate.cpp
)
target_link_libraries(rttloc PRIVATE rttloc::core CLI11::CLI11 rttloc_flags)
install(TARGETS rttloc RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(RTTLOC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RTTLOC_BUILD_BENCHMARKS)
  add_subdirectory(tests/bench)
endif()
