# pf::eval — rendering (Embree), the virtual range scanner, image and geometric metrics.
# Embree and TBB stay private. OpenCV's core is PUBLIC because images are cv::Mat in the
# module's headers (renderer.h, image_metrics.h): the CLI and the tests need its include path.
find_package(embree 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs quality)

add_library(pointfan_eval STATIC
  camera.cpp
  renderer.cpp
  image_io.cpp
  range_scanner.cpp
  image_metrics.cpp
  closest_point.cpp
  geometric_metrics.cpp
  topology.cpp
)
add_library(pf::eval ALIAS pointfan_eval)
target_include_directories(pointfan_eval PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pointfan_eval
  PUBLIC pf::pointcloud opencv_core
  PRIVATE embree opencv_imgproc opencv_imgcodecs opencv_quality TBB::tbb
          nlohmann_json::nlohmann_json Threads::Threads pointfan_warnings)
