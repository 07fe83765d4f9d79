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

if(HAZE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  if(bench_sources)
    add_executable(haze_bench ${bench_sources})
    target_link_libraries(haze_bench PRIVATE haze_core benchmark::benchmark benchmark::benchmark_main)
    target_compile_definitions(haze_bench PRIVATE HAZE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  endif()
endif()
