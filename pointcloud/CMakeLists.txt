# pf::pointcloud — the paper itself (Sections 3-6) and point-cloud I/O. Links Eigen,
# nanoflann and TBB, and for the file formats zlib (the CRC-32 of .pfh files) and liblzf (PCD
# binary_compressed); never PCL, CGAL, OpenCV or Embree.
#
# Each algorithm is one header + one .cpp, listed here by name.
add_library(pointfan_pointcloud STATIC
  # the one point cloud type and its files
  point_cloud.cpp
  atomic_file.cpp
  io.cpp
  ply_header.cpp
  ply_vertices.cpp
  ply_io.cpp
  ply_writer.cpp
  off_io.cpp
  xyz_io.cpp
  pcd_io.cpp
  conf.cpp
  # search structures and parallel helpers
  kd_tree.cpp
  knn.cpp
  query_distances.cpp
  mutable_knn.cpp
  morton.cpp
  parallel.cpp
  triangle_distance.cpp
  # Section 3: neighbourhoods, normals, orientation, fans
  neighbourhood.cpp
  tile_pipeline.cpp
  local_ring.cpp
  normals.cpp
  orientation.cpp
  fan_cover.cpp
  fan_selection.cpp
  fans.cpp
  fan_distance.cpp
  sampling.cpp
  range_image.cpp
  # Section 4: smoothing
  smoothing.cpp
  # Section 5: information, reduction, hierarchy, refinement
  information.cpp
  reduction.cpp
  reduction_options.cpp
  hierarchy.cpp
  refinement.cpp
  # Section 6: editing, spectrum filters, CSG
  editing.cpp
  spectrum.cpp
  normal_fairing.cpp
  triangle_bvh.cpp
  cell_grid.cpp
  inside_outside.cpp
  csg.cpp
)
add_library(pf::pointcloud ALIAS pointfan_pointcloud)
target_include_directories(pointfan_pointcloud PUBLIC ${PROJECT_SOURCE_DIR})

# zlib: crc32 for the checksums of .pfh hierarchies (zlib1g-dev).
find_package(ZLIB REQUIRED)
# liblzf (liblzf-dev): PCD's binary_compressed blocks. Found by header and library (Debian puts
# lzf.h in /usr/include/liblzf); its liblzf-config.cmake is Debian's own addition.
find_path(PF_LZF_INCLUDE_DIR lzf.h PATH_SUFFIXES liblzf REQUIRED)
find_library(PF_LZF_LIBRARY lzf REQUIRED)
add_library(pf_lzf UNKNOWN IMPORTED GLOBAL)
set_target_properties(pf_lzf PROPERTIES IMPORTED_LOCATION ${PF_LZF_LIBRARY}
                                        INTERFACE_INCLUDE_DIRECTORIES ${PF_LZF_INCLUDE_DIR})
add_library(pf::lzf ALIAS pf_lzf)

target_link_libraries(pointfan_pointcloud
  PUBLIC Eigen3::Eigen
  PRIVATE nanoflann::nanoflann TBB::tbb Threads::Threads ZLIB::ZLIB pf::lzf pointfan_warnings)
