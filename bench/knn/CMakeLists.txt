# kNN of every point: the sweep over Morton cells (KnnSweep) against one kd-tree (nanoflann)
# search per point (KnnIndex::nearestOfPoint), in the same run.
add_executable(knn_bench knn_bench.cpp)
target_link_libraries(knn_bench PRIVATE pf::pointcloud benchmark::benchmark TBB::tbb
                                        pointfan_warnings)
target_compile_definitions(knn_bench PRIVATE PF_DEFAULT_DATA_DIR="${PF_DEFAULT_DATA_DIR}"
                                             PF_SHARED_DATA_DIR="${PF_SHARED_DATA_DIR}")
# commit and machine in the JSON context (bench/bench_report.h)
target_compile_definitions(knn_bench PRIVATE PF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(knn_bench PRIVATE nlohmann_json::nlohmann_json)
