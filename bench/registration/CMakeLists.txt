# Registration benchmark: our merge of the ten bunny scans against PCL's and Open3D's
# point-to-plane ICP on the same pairs, Open3D's multiway registration and CloudCompare's ICP,
# all in one run (bench/registration/README in the program's --help).
if(TARGET pf::registration)
  # PCL components: those pcl_peer.cpp includes (filters/voxel_grid.h, registration/icp.h;
  # kdtree and search under the ICP).
  find_package(PCL 1.13 QUIET COMPONENTS common kdtree search filters registration)
  find_package(Open3D QUIET)
  find_package(OpenMP QUIET COMPONENTS CXX)  # Open3D's parallel loops: their thread count is set
  if(PCL_FOUND AND Open3D_FOUND AND OpenMP_CXX_FOUND)
    add_library(pf_bench_registration_pcl STATIC pcl_peer.cpp)
    target_include_directories(pf_bench_registration_pcl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
    target_compile_definitions(pf_bench_registration_pcl PRIVATE ${PCL_DEFINITIONS})
    target_link_libraries(pf_bench_registration_pcl PUBLIC Eigen3::Eigen PRIVATE ${PCL_LIBRARIES})
    add_library(pf_bench_registration_open3d STATIC open3d_peer.cpp)
    target_link_libraries(pf_bench_registration_open3d PUBLIC Eigen3::Eigen
                          PRIVATE Open3D::Open3D OpenMP::OpenMP_CXX)
    add_executable(registration_bench registration_bench.cpp $<TARGET_OBJECTS:pointfan_huge_pages>)
    target_link_libraries(registration_bench PRIVATE pf::registration pf_bench_registration_pcl
                          pf_bench_registration_open3d nlohmann_json::nlohmann_json CLI11::CLI11
                          pointfan_warnings)
    target_compile_definitions(registration_bench PRIVATE PF_SHARED_DATA_DIR="${PF_SHARED_DATA_DIR}"
                                                          PF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  else()
    message(STATUS "bench/registration: PCL, Open3D or OpenMP not found, registration_bench not built")
  endif()
endif()
