# One test executable per header of pointcloud/ (tests/pointcloud/X_test.cpp tests pointcloud/X.h).
# orientation.h has none of its own: normals_test.cpp tests the normals it orients (the
# spanning-tree walk, the towards-scanner rule and no orientation at all).
foreach(t point_cloud atomic_file io ply_io off_io xyz_io pcd_io conf
          kd_tree knn query_distances mutable_knn parallel triangle_distance
          angle neighbourhood local_ring normals fan_cover fan_selection fans fan_distance sampling range_image
          tile_pipeline
          smoothing
          information reduction hierarchy refinement
          editing spectrum normal_fairing csg
          degenerate)
  pf_add_test(pointcloud_${t}_test SOURCES ${t}_test.cpp LIBS pf::pointcloud TBB::tbb)
endforeach()
