cmake_minimum_required(VERSION 3.25)
project(haze VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HAZE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HAZE_BUILD_TESTS "Build the test suite" ON)
option(HAZE_BUILD_BENCH "Build the Google Benchmark micro-benchmarks" ON)
option(HAZE_WERROR "Treat warnings as errors" OFF)
option(HAZE_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; with ASan and UBSan)" OFF)
option(HAZE_TSAN "Build with ThreadSanitizer (the flow-graph tests: cmake --preset tsan)" OFF)

if(HAZE_TSAN AND (HAZE_SANITIZE OR HAZE_FUZZ))
  message(FATAL_ERROR "HAZE_TSAN cannot be combined with HAZE_SANITIZE or HAZE_FUZZ (ASan and TSan exclude each other)")
endif()
if(HAZE_TSAN AND HAZE_BUILD_BENCH)
  message(STATUS "HAZE_TSAN: turning HAZE_BUILD_BENCH off")
  set(HAZE_BUILD_BENCH OFF CACHE BOOL "Build the Google Benchmark micro-benchmarks" FORCE)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
if(HAZE_WERROR)
  add_compile_options(-Werror)
endif()
if(HAZE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(HAZE_TSAN)
  # Use with an optimised build type (the tsan preset: RelWithDebInfo, -O2 -g).
  # oneTBB is linked instrumented (below); Embree and the other Debian
  # libraries are not: tests/tsan.supp says what that costs.
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
if(HAZE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "HAZE_FUZZ needs clang (cmake --preset fuzz)")
  endif()
  # Coverage instrumentation everywhere; the fuzzer's main only in the targets.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(HAZE_TSAN)
  # TSan sees synchronisation only in instrumented code. Debian's libtbb is not,
  # so every hand-over between oneTBB tasks would be reported as a race on
  # haze's data: link a oneTBB built with -fsanitize=thread instead (scripts/
  # setup.sh tsan builds one from Debian's source). Searched for on every
  # configure, so a cached system TBB_DIR cannot stand in for it.
  set(HAZE_TSAN_TBB_PREFIX "${CMAKE_BINARY_DIR}/onetbb" CACHE PATH
      "Install prefix of a oneTBB built with -fsanitize=thread (HAZE_TSAN)")
  unset(TBB_DIR CACHE)
  find_package(TBB CONFIG QUIET PATHS ${HAZE_TSAN_TBB_PREFIX} NO_DEFAULT_PATH)
  if(NOT TBB_FOUND)
    message(FATAL_ERROR "HAZE_TSAN needs a oneTBB built with ThreadSanitizer in "
            "HAZE_TSAN_TBB_PREFIX (${HAZE_TSAN_TBB_PREFIX}): run scripts/setup.sh tsan, which builds it there")
  endif()
else()
  find_package(TBB REQUIRED)
endif()
find_package(embree 3 REQUIRED)
find_package(OpenEXR REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(assimp REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)

configure_file(engine/util/version.h.in ${CMAKE_BINARY_DIR}/generated/engine/util/version.h @ONLY)

# Everything but the CLI entry point goes into one library that the tests link.
file(GLOB_RECURSE HAZE_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/engine/*.cpp
  ${CMAKE_SOURCE_DIR}/integrators/*.cpp
  ${CMAKE_SOURCE_DIR}/mstables/*.cpp
  ${CMAKE_SOURCE_DIR}/jobs/*.cpp)
list(FILTER HAZE_SOURCES EXCLUDE REGEX ".*/jobs/main\\.cpp$")

add_library(haze_core STATIC ${HAZE_SOURCES})
if(HAZE_SANITIZE OR HAZE_FUZZ)
  # oneTBB 2021.8's flow-graph headers downcast a task after running its
  # destructor (graph_task::destruct_and_deallocate), which UBSan's vptr check
  # reports; the object memory is still valid. Only the pipeline includes them.
  set_source_files_properties(engine/graph/pipeline.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=vptr)
endif()
target_include_directories(haze_core PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(haze_core PUBLIC
  TBB::tbb embree OpenEXR::OpenEXR nlohmann_json::nlohmann_json spdlog::spdlog CLI11::CLI11
  assimp::assimp PkgConfig::XXHASH PkgConfig::ZSTD PkgConfig::STB)

add_executable(haze jobs/main.cpp)
target_link_libraries(haze PRIVATE haze_core)

if(HAZE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(HAZE_FUZZ)
  file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/fuzz/*_fuzz.cpp)
  foreach(source ${fuzz_sources})
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_link_libraries(${name} PRIVATE haze_core)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    target_compile_definitions(${name} PRIVATE HAZE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  endforeach()
endif()
