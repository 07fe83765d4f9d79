find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per test family; each file in the folder is one part of it.
foreach(family unit stat physics e2e slurm)
  file(GLOB family_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${family}/*.cpp)
  if(family_sources)
    add_executable(haze_${family}_tests ${family_sources})
    target_link_libraries(haze_${family}_tests PRIVATE haze_core GTest::gtest GTest::gtest_main)
    target_compile_definitions(haze_${family}_tests PRIVATE
      HAZE_SOURCE_DIR="${CMAKE_SOURCE_DIR}" HAZE_BINARY="$<TARGET_FILE:haze>")
    add_dependencies(haze_${family}_tests haze)
    gtest_discover_tests(haze_${family}_tests
      WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
      PROPERTIES LABELS ${family}
      DISCOVERY_TIMEOUT 60)
  endif()
endforeach()

# The published cases again at 10x their budgets (tests/physics/
# published_cases_test.cpp): label "long", left out of the default presets;
# run them with `ctest --preset long`.
if(TARGET haze_physics_tests)
  gtest_discover_tests(haze_physics_tests
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
    TEST_FILTER "PublishedCases*"
    TEST_PREFIX "long."
    PROPERTIES LABELS long ENVIRONMENT HAZE_TEST_SCALE=10
    DISCOVERY_TIMEOUT 60)
endif()

if(HAZE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  if(bench_sources)
    add_executable(haze_bench ${bench_sources})
    target_link_libraries(haze_bench PRIVATE haze_core benchmark::benchmark benchmark::benchmark_main)
    target_compile_definitions(haze_bench PRIVATE HAZE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  endif()
endif()
