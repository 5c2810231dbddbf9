# bench/baselines: baseline_peer calls each baseline's library function directly, the way the
# library's documentation or example does, at the settings `pointfan reconstruct --settings
# defaults` claims to use; run.py times both on the same points in the same run (issue 19:
# each baseline within 1.3x of its library called directly). One static library per peer
# library, as in baselines/: a CGAL translation unit takes minutes and ~2.7 GB to compile, and
# PCL's definitions stay with the PCL one. The same targets and definitions as
# baselines/CMakeLists.txt link CGAL, PCL and Open3D.
if(NOT TARGET pf::baselines)
  return()
endif()
include(CGAL_Eigen3_support)  # Poisson's linear solver
find_package(PCL 1.13 QUIET COMPONENTS common kdtree search surface)
find_package(Open3D QUIET)
# PCL and Open3D parallelise with OpenMP: --threads sets its thread count as well as TBB's.
find_package(OpenMP QUIET)
if(NOT (TARGET CGAL::Eigen3_support AND PCL_FOUND AND Open3D_FOUND AND OpenMP_CXX_FOUND))
  message(STATUS "bench/baselines: CGAL's Eigen support, PCL, Open3D or OpenMP not found, "
                 "baseline_peer not built")
  return()
endif()

add_library(pf_bench_baselines_cgal STATIC cgal_delaunay_peer.cpp cgal_alpha_peer.cpp
                                           cgal_poisson_peer.cpp)
target_link_libraries(pf_bench_baselines_cgal PUBLIC pf::pointcloud
                      PRIVATE CGAL::CGAL CGAL::Eigen3_support pointfan_warnings)

add_library(pf_bench_baselines_pcl STATIC pcl_peer.cpp)
target_include_directories(pf_bench_baselines_pcl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(pf_bench_baselines_pcl PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(pf_bench_baselines_pcl PUBLIC pf::pointcloud
                      PRIVATE ${PCL_LIBRARIES} pointfan_warnings)

add_library(pf_bench_baselines_open3d STATIC open3d_peer.cpp)
target_link_libraries(pf_bench_baselines_open3d PUBLIC pf::pointcloud
                      PRIVATE Open3D::Open3D pointfan_warnings)

# The huge-page allocator of pointfan-modules, so that both sides of the comparison allocate
# alike (issue 19, "same conditions").
add_executable(baseline_peer main.cpp $<TARGET_OBJECTS:pointfan_huge_pages>)
target_link_libraries(baseline_peer PRIVATE pf_bench_baselines_cgal pf_bench_baselines_pcl
                      pf_bench_baselines_open3d pf::pointcloud CLI11::CLI11
                      nlohmann_json::nlohmann_json TBB::tbb OpenMP::OpenMP_CXX pointfan_warnings)
