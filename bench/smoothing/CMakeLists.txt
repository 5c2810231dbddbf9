# Smoothing benchmark: our operators (Linsen's geometric one, Taubin, Laplace) against CGAL's
# jet_smooth_point_set and bilateral_smooth_point_set on noisy bunny samples, in one run, with
# the distance to the true surface measured by CGAL's AABB tree. CGAL is linked only by the
# peer library here (cgal_peer.cpp), never by the core.
find_package(CGAL QUIET)
if(CGAL_FOUND)
  include(CGAL_TBB_support OPTIONAL RESULT_VARIABLE PF_CGAL_TBB)
  include(CGAL_Eigen3_support OPTIONAL)
  add_library(pf_bench_smoothing_cgal STATIC cgal_peer.cpp)
  target_include_directories(pf_bench_smoothing_cgal PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(pf_bench_smoothing_cgal PUBLIC Eigen3::Eigen PRIVATE CGAL::CGAL TBB::tbb)
  if(TARGET CGAL::TBB_support)
    target_link_libraries(pf_bench_smoothing_cgal PRIVATE CGAL::TBB_support)
  endif()
  if(TARGET CGAL::Eigen3_support)
    target_link_libraries(pf_bench_smoothing_cgal PRIVATE CGAL::Eigen3_support)
  endif()
  add_executable(smoothing_bench smoothing_bench.cpp $<TARGET_OBJECTS:pointfan_huge_pages>)
  target_link_libraries(smoothing_bench PRIVATE pf::pointcloud pf_bench_smoothing_cgal TBB::tbb
                        nlohmann_json::nlohmann_json CLI11::CLI11 pointfan_warnings)
  target_compile_definitions(smoothing_bench PRIVATE PF_DEFAULT_DATA_DIR="${PF_DEFAULT_DATA_DIR}"
                                                       PF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
else()
  message(STATUS "bench/smoothing: CGAL not found, smoothing_bench not built")
endif()
