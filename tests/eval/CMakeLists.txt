# One test executable per header of eval/ (tests/eval/X_test.cpp tests eval/X.h).
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
foreach(t camera renderer range_scanner image_metrics geometric_metrics topology)
  pf_add_test(eval_${t}_test SOURCES ${t}_test.cpp shapes.cpp
              LIBS pf::eval pf::pointcloud opencv_imgcodecs opencv_imgproc nlohmann_json::nlohmann_json)
endforeach()
