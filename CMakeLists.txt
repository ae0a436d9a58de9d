cmake_minimum_required(VERSION 3.25)
project(mmrl_farm VERSION 0.1.0 DESCRIPTION "Multiple model-based RL experiment farm" LANGUAGES CXX)

# ---- Options (one prefix: MMRL_) --------------------------------------------
option(MMRL_WERROR "Treat warnings in project code as errors (CI turns this on)" OFF)
option(MMRL_SANITIZE "Build everything with AddressSanitizer and UBSan" OFF)
option(MMRL_BUILD_TESTS "Build the GoogleTest suites" ON)
option(MMRL_BUILD_BENCH "Build the benchmarks under bench/" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# All binaries land in build/bin/.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

if(MMRL_SANITIZE)
  # Sanitizers must cover every translation unit, generated code included.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- Dependencies: Debian bookworm packages only ----------------------------
find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(Protobuf REQUIRED)  # module mode: Debian ships no protobuf CMake config
find_package(TBB REQUIRED CONFIG)
find_package(SQLite3 REQUIRED)
find_package(absl REQUIRED CONFIG)
find_package(gRPC CONFIG REQUIRED)  # here too (proto/ uses it) for its version in the provenance
find_package(Threads REQUIRED)
option(MMRL_STATIC_DEPS "link gRPC, protobuf, abseil, SQLite and theirs from their static archives" ON)
if(MMRL_STATIC_DEPS)
  include(cmake/static_deps.cmake)
  mmrl_use_static_archives()
endif()

# ---- Flags for project code only (never for generated code) -----------------
add_library(mmrl_flags INTERFACE)
target_compile_options(mmrl_flags INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align -Wunused
  -Woverloaded-virtual -Wnull-dereference -Wformat=2 -Wimplicit-fallthrough
  # Determinism: no contraction of a*b+c into FMA, whatever the target flags.
  # Never add -ffast-math or -march=native: they change results bit for bit.
  -ffp-contract=off)
if(MMRL_WERROR)
  target_compile_options(mmrl_flags INTERFACE -Werror)
endif()
target_include_directories(mmrl_flags INTERFACE ${PROJECT_SOURCE_DIR})

# ---- Provenance: what base/build_info.h reports ------------------------------
# The configure-time facts here; the git state is read on every build by the
# mmrl_build_info target (base/CMakeLists.txt, cmake/build_info.cmake).
string(TOUPPER "${CMAKE_BUILD_TYPE}" mmrl_bt)
get_target_property(mmrl_flag_list mmrl_flags INTERFACE_COMPILE_OPTIONS)
list(JOIN mmrl_flag_list " " mmrl_flag_text)
set(MMRL_BI_COMPILER "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
string(STRIP "${CMAKE_BUILD_TYPE}: ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${mmrl_bt}} ${mmrl_flag_text}"
       MMRL_BI_FLAGS)
if(MMRL_SANITIZE)
  string(APPEND MMRL_BI_FLAGS " -fsanitize=address,undefined")
endif()
string(REGEX REPLACE "  +" " " MMRL_BI_FLAGS "${MMRL_BI_FLAGS}")
configure_file(cmake/build_info_config.cmake.in ${PROJECT_BINARY_DIR}/build_info_config.cmake @ONLY)

add_subdirectory(base)
add_subdirectory(stats)
add_subdirectory(proto)
add_subdirectory(core)
add_subdirectory(checks)
add_subdirectory(server)
add_subdirectory(runner)
add_subdirectory(claims)
add_subdirectory(worker)
add_subdirectory(client)
add_subdirectory(dashboard)

if(MMRL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(MMRL_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
