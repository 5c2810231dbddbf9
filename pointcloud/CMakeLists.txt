# pf::pointcloud — the paper itself (Sections 3-6) and point-cloud I/O. Links Eigen,
# nanoflann and TBB only; never PCL, CGAL, OpenCV or Embree.
#
# Each algorithm is one header + one .cpp, listed here by name.
set(PF_POINTCLOUD_SOURCES
  point_cloud.cpp
)
# Algorithms being written in parallel: each is added as soon as its source exists.
# (Integration replaces this with the plain list above.)
foreach(src
    io.cpp ply_io.cpp off_io.cpp xyz_io.cpp pcd_io.cpp atomic_file.cpp
    knn.cpp morton.cpp neighbourhood.cpp normals.cpp orientation.cpp fans.cpp sampling.cpp
    range_image.cpp
    triangle_bvh.cpp cell_grid.cpp inside_outside.cpp
    smoothing.cpp
    information.cpp reduction.cpp hierarchy.cpp refinement.cpp
    editing.cpp spectrum.cpp csg.cpp)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
    list(APPEND PF_POINTCLOUD_SOURCES ${src})
  endif()
endforeach()

add_library(pointfan_pointcloud STATIC ${PF_POINTCLOUD_SOURCES})
add_library(pf::pointcloud ALIAS pointfan_pointcloud)
target_include_directories(pointfan_pointcloud PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pointfan_pointcloud
  PUBLIC Eigen3::Eigen
  PRIVATE nanoflann::nanoflann TBB::tbb Threads::Threads pointfan_warnings)
