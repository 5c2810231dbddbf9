# Benchmarks: Google Benchmark targets and peer programs, one folder per area, each measured
# against the peer library in the same run.
find_package(benchmark REQUIRED)
# Peer programs include their own headers from the repository root, as everything else does.
include_directories(${PROJECT_SOURCE_DIR})
# CGAL's support modules (CGAL_TBB_support, CGAL_Eigen3_support) sit beside its config; a second
# find_package(CGAL) in a subfolder does not put them on the module path again.
find_package(CGAL QUIET)
if(CGAL_DIR)
  list(APPEND CMAKE_MODULE_PATH "${CGAL_DIR}")
endif()
# bench/large and bench/python are scripts that drive the built programs (scripts/bench).
foreach(area io knn fans smoothing reduction registration eval modelling csg)
  add_subdirectory(${area})
endforeach()
# bench/baselines: each baseline's library called directly, against `pointfan reconstruct`.
add_subdirectory(baselines)

# `cmake --build --preset release --target benchmarks` builds every benchmark program. A program
# whose peer library (PCL, CGAL, Open3D) or measured module was not found is not defined, and is
# left out here.
add_custom_target(benchmarks)
foreach(t ply_read_bench knn_bench cgal_normals_peer smoothing_bench reduction_bench registration_bench
          bench_eval_render modelling_bench csg_classifier_bench baseline_peer)
  if(TARGET ${t})
    add_dependencies(benchmarks ${t})
  endif()
endforeach()
