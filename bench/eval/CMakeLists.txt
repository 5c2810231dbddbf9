# Rendering throughput: fans of 10^6 points against plain Embree primary rays, same run.
if(NOT TARGET pf::eval)
  return()
endif()
add_executable(bench_eval_render render_bench.cpp)
target_link_libraries(bench_eval_render PRIVATE pf::eval pf::pointcloud benchmark::benchmark
                                                CLI11::CLI11 pointfan_warnings)
target_compile_definitions(bench_eval_render PRIVATE PF_DEFAULT_DATA_DIR="${PF_DEFAULT_DATA_DIR}")
# commit and machine in the JSON context (bench/bench_report.h)
target_compile_definitions(bench_eval_render PRIVATE PF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_eval_render PRIVATE nlohmann_json::nlohmann_json)
