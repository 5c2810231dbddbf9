# One test executable per header of registration/ (tests/registration/X_test.cpp tests registration/X.h).
# The .conf reader's tests are tests/pointcloud/conf_test.cpp (the reader is pointcloud/conf.h).
foreach(t range_scan icp coarse pose_graph merge depth_image_io nearest)
  pf_add_test(registration_${t}_test SOURCES ${t}_test.cpp LIBS pf::registration TBB::tbb nlohmann_json::nlohmann_json)
endforeach()
pf_add_test(registration_pose_error_test SOURCES pose_error_test.cpp LIBS pf::registration)
