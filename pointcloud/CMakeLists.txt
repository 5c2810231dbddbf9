# pf::pointcloud — the paper itself (Sections 3-6) and point-cloud I/O. Links Eigen,
# nanoflann and TBB only; never PCL, CGAL, OpenCV or Embree.
#
# Each algorithm is one header + one .cpp, listed here by name.
add_library(pointfan_pointcloud STATIC
  # the one point cloud type and its files
  point_cloud.cpp
  atomic_file.cpp
  io.cpp
  ply_io.cpp
  off_io.cpp
  xyz_io.cpp
  pcd_io.cpp
  conf.cpp
  # search structures and parallel helpers
  kd_tree.cpp
  knn.cpp
  mutable_knn.cpp
  morton.cpp
  parallel.cpp
  triangle_distance.cpp
  # Section 3: neighbourhoods, normals, orientation, fans
  neighbourhood.cpp
  local_ring.cpp
  normals.cpp
  orientation.cpp
  fans.cpp
  fan_distance.cpp
  sampling.cpp
  range_image.cpp
  # Section 4: smoothing
  smoothing.cpp
  # Section 5: information, reduction, hierarchy, refinement
  information.cpp
  reduction.cpp
  hierarchy.cpp
  refinement.cpp
  # Section 6: editing, spectrum filters, CSG
  editing.cpp
  spectrum.cpp
  csg.cpp
)
add_library(pf::pointcloud ALIAS pointfan_pointcloud)
target_include_directories(pointfan_pointcloud PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pointfan_pointcloud
  PUBLIC Eigen3::Eigen
  PRIVATE nanoflann::nanoflann TBB::tbb Threads::Threads pointfan_warnings)
