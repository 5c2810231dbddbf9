# Reduction benchmark: our reduction by information content (Linsen 2001, Section 5.1) against
# CGAL's hierarchy_simplify_point_set, grid_simplify_point_set and
# wlop_simplify_and_regularize_point_set, at the same output count, in one run; each result is
# measured by the distance from the original points to its triangle fans. CGAL is linked only by
# the peer library here (cgal_peer.cpp), never by the core.
find_package(CGAL QUIET)
if(CGAL_FOUND)
  include(CGAL_TBB_support OPTIONAL)
  add_library(pf_bench_reduction_cgal STATIC cgal_peer.cpp)
  target_link_libraries(pf_bench_reduction_cgal PUBLIC Eigen3::Eigen PRIVATE CGAL::CGAL TBB::tbb)
  if(TARGET CGAL::TBB_support)
    target_link_libraries(pf_bench_reduction_cgal PRIVATE CGAL::TBB_support)
  endif()
  add_executable(reduction_bench reduction_bench.cpp $<TARGET_OBJECTS:pointfan_huge_pages>)
  target_link_libraries(reduction_bench PRIVATE pf::pointcloud pf_bench_reduction_cgal TBB::tbb
                        nlohmann_json::nlohmann_json CLI11::CLI11 pointfan_warnings)
  target_compile_definitions(reduction_bench PRIVATE PF_DEFAULT_DATA_DIR="${PF_DEFAULT_DATA_DIR}"
                                                       PF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
else()
  message(STATUS "bench/reduction: CGAL not found, reduction_bench not built")
endif()
