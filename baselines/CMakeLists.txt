# pf::baselines — mesh reconstruction baselines (CGAL, PCL, Open3D) behind one interface,
# baselines/reconstruction.h. One translation unit per library-heavy method: each CGAL one
# takes 1.5-4 min and ~2.7 GB to compile, so they are kept apart and never included from a
# public header. CGAL and Open3D are found GLOBAL: their imported targets must reach the program
# that links this static library. (PCL is not: its config cannot be found twice GLOBAL, and
# its plain library names resolve anyway.)
find_package(CGAL REQUIRED GLOBAL)
include(CGAL_Eigen3_support)
# PCL components: those pcl_gp3.cpp, pcl_hoppe.cpp and pcl_adapter.h include (surface, search,
# kdtree through pcl/search/kdtree.h, common).
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search surface)
find_package(Open3D REQUIRED GLOBAL)

add_library(pointfan_baselines STATIC
  reconstruction.cpp  # the dispatcher: checks, spacing, normals, the method table, timing
  mesh_repair.cpp     # the clean-up every method's mesh goes through (no third-party header)
  cgal_delaunay.cpp
  cgal_alpha.cpp
  cgal_poisson.cpp
  pcl_gp3.cpp
  pcl_hoppe.cpp
  open3d_bpa.cpp
  open3d_tsdf.cpp)
add_library(pf::baselines ALIAS pointfan_baselines)
target_include_directories(pointfan_baselines PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(pointfan_baselines SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(pointfan_baselines PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(pointfan_baselines
  PUBLIC pf::pointcloud
  PRIVATE CGAL::CGAL CGAL::Eigen3_support ${PCL_LIBRARIES} Open3D::Open3D
          TBB::tbb Threads::Threads pointfan_warnings)
