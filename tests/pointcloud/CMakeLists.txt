# One test executable per header of pointcloud/ (tests/pointcloud/X_test.cpp tests pointcloud/X.h).
# Tests being written in parallel are added as soon as their source exists.
foreach(t point_cloud io ply_io off_io xyz_io pcd_io kd_tree knn mutable_knn parallel local_ring
          triangle_distance fan_distance angle neighbourhood normals orientation fans sampling range_image atomic_file
          smoothing information reduction hierarchy refinement editing spectrum csg degenerate)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}_test.cpp)
    pf_add_test(pointcloud_${t}_test SOURCES ${t}_test.cpp LIBS pf::pointcloud TBB::tbb)
  endif()
endforeach()
