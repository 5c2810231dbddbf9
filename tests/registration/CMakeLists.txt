# One test executable per header of registration/ (tests/registration/X_test.cpp tests registration/X.h).
foreach(t conf range_scan icp coarse pose_graph merge depth_image_io nearest)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}_test.cpp)
    pf_add_test(registration_${t}_test SOURCES ${t}_test.cpp LIBS pf::registration TBB::tbb nlohmann_json::nlohmann_json)
  endif()
endforeach()
pf_add_test(registration_pose_error_test SOURCES pose_error_test.cpp LIBS pf::registration)
