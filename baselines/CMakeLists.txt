# pf::baselines — mesh reconstruction baselines (CGAL, PCL, Open3D) behind one interface,
# baselines/reconstruction.h. One translation unit per library-heavy method: each CGAL one
# takes 1.5-4 min and ~2.7 GB to compile, so they are kept apart and never included from a
# public header. CGAL and Open3D are found GLOBAL: their imported targets must reach the program
# that links this static library. (PCL is not: its config cannot be found twice GLOBAL, and
# its plain library names resolve anyway.)
find_package(CGAL REQUIRED GLOBAL)
include(CGAL_Eigen3_support)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search surface)
find_package(Open3D REQUIRED GLOBAL)

set(PF_BASELINES_SOURCES
  reconstruction.cpp
  cgal_delaunay.cpp
  cgal_alpha.cpp
  cgal_poisson.cpp
  pcl_gp3.cpp
  pcl_hoppe.cpp
  open3d_bpa.cpp
  open3d_tsdf.cpp
)
set(PF_BASELINES_PRESENT)
foreach(src ${PF_BASELINES_SOURCES})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
    list(APPEND PF_BASELINES_PRESENT ${src})
  endif()
endforeach()

add_library(pointfan_baselines STATIC ${PF_BASELINES_PRESENT})
add_library(pf::baselines ALIAS pointfan_baselines)
target_include_directories(pointfan_baselines PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(pointfan_baselines SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(pointfan_baselines PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(pointfan_baselines
  PUBLIC pf::pointcloud
  PRIVATE CGAL::CGAL CGAL::Eigen3_support ${PCL_LIBRARIES} Open3D::Open3D nanoflann::nanoflann
          TBB::tbb Threads::Threads pointfan_warnings)
