# pf::registration — range scans, pairwise ICP, coarse alignment, all views
# together (pose graph), merging. PCL and OpenCV stay private: no public header includes them.
# PCL components: those the sources include (coarse.cpp: features, registration, search;
# gicp.cpp: registration; pcl/search/kdtree.h: kdtree). No io: nothing here reads or writes
# through PCL. VTK still comes along: PCL's config finds it as an optional dependency of
# features (through 2d) and puts it in PCL_LIBRARIES.
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search features registration)
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs)

# The .conf reader is pointcloud/conf.h (baselines/ reads .conf files too).
add_library(pointfan_registration STATIC
  nearest.cpp         # nearest neighbours on the core's kd-tree
  range_scan.cpp
  icp.cpp
  gicp.cpp            # PCL GeneralizedIterativeClosestPoint (heavy TU)
  coarse.cpp          # PCL FPFH + SampleConsensusPrerejective (heavy TU)
  pose_graph.cpp
  pose_error.cpp      # rotation and translation between poses (the demo's registration errors)
  merge.cpp
  depth_image_io.cpp)
add_library(pf::registration ALIAS pointfan_registration)
target_include_directories(pointfan_registration PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(pointfan_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(pointfan_registration PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(pointfan_registration
  PUBLIC pf::pointcloud
  PRIVATE ${PCL_LIBRARIES} ${OpenCV_LIBS} nlohmann_json::nlohmann_json TBB::tbb Threads::Threads
          pointfan_warnings)
