# Benchmarks: Google Benchmark targets and peer programs, one folder per area, each measured
# against the peer library in the same run.
find_package(benchmark REQUIRED)
foreach(area io fans smoothing reduction baselines registration eval)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
