# PLY reading: our reader against PCL's in the same run. PCL is linked by this target only.
find_package(PCL 1.13 QUIET COMPONENTS common io)
if(NOT PCL_FOUND)
  message(STATUS "bench/io: PCL common/io not found, ply_read_bench is not built")
  return()
endif()
add_executable(ply_read_bench ply_read_bench.cpp)
target_include_directories(ply_read_bench SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(ply_read_bench PRIVATE pf::pointcloud benchmark::benchmark ${PCL_LIBRARIES}
                                             pointfan_warnings)
# commit and machine in the JSON context (bench/bench_report.h)
target_compile_definitions(ply_read_bench PRIVATE PF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(ply_read_bench PRIVATE nlohmann_json::nlohmann_json)
