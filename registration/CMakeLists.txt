# pf::registration — range scans and .conf files, pairwise ICP, coarse alignment, all views
# together (pose graph), merging. PCL and OpenCV stay private: no public header includes them.
find_package(PCL 1.13 REQUIRED COMPONENTS common io kdtree search features registration)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)

# Sources written in parallel are added as soon as they exist (integration lists them plainly).
set(PF_REGISTRATION_SOURCES)
foreach(src
    conf.cpp
    nearest.cpp         # our kd-tree class (nanoflann, hidden)
    range_scan.cpp
    icp.cpp
    gicp.cpp            # PCL GeneralizedIterativeClosestPoint (heavy TU)
    coarse.cpp          # PCL FPFH + SampleConsensusPrerejective (heavy TU)
    pose_graph.cpp
    pose_error.cpp      # rotation and translation between poses (the demo's registration errors)
    merge.cpp
    depth_image_io.cpp)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
    list(APPEND PF_REGISTRATION_SOURCES ${src})
  endif()
endforeach()
add_library(pointfan_registration STATIC ${PF_REGISTRATION_SOURCES})
add_library(pf::registration ALIAS pointfan_registration)
target_include_directories(pointfan_registration PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(pointfan_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(pointfan_registration PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(pointfan_registration
  PUBLIC pf::pointcloud
  PRIVATE ${PCL_LIBRARIES} ${OpenCV_LIBS} nanoflann::nanoflann nlohmann_json::nlohmann_json TBB::tbb Threads::Threads
          pointfan_warnings)
