# libFuzzer targets for every reader (the fuzz preset: clang, the whole build compiled with
# -fsanitize=fuzzer-no-link,address,undefined; each target linked with -fsanitize=fuzzer).
# scripts/fuzz builds them and runs each for a bounded time.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "fuzz/: libFuzzer needs clang (use the fuzz preset: cmake --preset fuzz)")
endif()

# pf_add_fuzzer(NAME SOURCES src... LIBS lib...)
function(pf_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE pf::pointcloud ${F_LIBS} pointfan_warnings)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endfunction()

# Point-cloud and mesh readers, through readFile (dispatch by extension).
foreach(format ply off xyz pcd)
  pf_add_fuzzer(fuzz_${format} SOURCES fuzz_${format}.cpp)
endforeach()
# The core decompresses PCD's binary_compressed blocks with the shared liblzf, which the
# sanitizers cannot see into: fuzz_pcd compiles liblzf's decompressor from the source Debian
# ships with liblzf-dev, instrumented; the executable's definition takes precedence.
find_file(PF_LZF_DECOMPRESSOR_SOURCE lzf_d.c PATHS /usr/src/liblzf NO_DEFAULT_PATH)
if(PF_LZF_DECOMPRESSOR_SOURCE)
  target_sources(fuzz_pcd PRIVATE ${PF_LZF_DECOMPRESSOR_SOURCE})
  # Upstream's code, not ours: its -Wexpansion-to-defined warnings are not ours to fix.
  set_source_files_properties(${PF_LZF_DECOMPRESSOR_SOURCE} PROPERTIES COMPILE_OPTIONS -w)
else()
  message(STATUS "fuzz: /usr/src/liblzf/lzf_d.c not found, fuzz_pcd uses the uninstrumented liblzf")
endif()

# The .pfh hierarchy reader and reinsertion.
pf_add_fuzzer(fuzz_pfh SOURCES fuzz_pfh.cpp)

# The Stanford .conf reader (pointcloud/conf.h).
pf_add_fuzzer(fuzz_conf SOURCES fuzz_conf.cpp)

# The registration module's parsers, compiled here without the module (which links PCL).
set(PF_REGISTRATION_DIR ${PROJECT_SOURCE_DIR}/registration)
# depth_image_io.cpp needs OpenCV (the image) and, for depthImageToScan, range_scan.cpp and
# nearest.cpp (the core's kd-tree); none of them needs PCL.
find_package(OpenCV QUIET COMPONENTS core imgcodecs)
if(OpenCV_FOUND)
  pf_add_fuzzer(fuzz_depth_sidecar
    SOURCES fuzz_depth_sidecar.cpp ${PF_REGISTRATION_DIR}/depth_image_io.cpp
            ${PF_REGISTRATION_DIR}/range_scan.cpp ${PF_REGISTRATION_DIR}/nearest.cpp
    LIBS ${OpenCV_LIBS} nlohmann_json::nlohmann_json TBB::tbb)
  target_include_directories(fuzz_depth_sidecar SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
else()
  message(STATUS "fuzz: OpenCV not found, fuzz_depth_sidecar left out")
endif()

# The edit JSON of `pointfan edit` (pointcloud/editing.h parseEdit).
pf_add_fuzzer(fuzz_edit SOURCES fuzz_edit.cpp)
