find_package(GTest REQUIRED)
include(GoogleTest)

# Tests find the Stanford scans and the CGAL demo data through these; a test whose data is
# absent is skipped with a message saying which path it looked for.
set(PF_TEST_DEFINITIONS
  PF_SHARED_DATA_DIR="${PF_SHARED_DATA_DIR}"
  PF_DEFAULT_DATA_DIR="${PF_DEFAULT_DATA_DIR}"
  PF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PF_BINARY_DIR="${PROJECT_BINARY_DIR}")

# pf_add_test(NAME SOURCES src... LIBS lib...): one GoogleTest executable, cases discovered.
function(pf_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} pf_test_support GTest::gtest GTest::gtest_main pointfan_warnings)
  target_compile_definitions(${name} PRIVATE ${PF_TEST_DEFINITIONS})
  # No -fPIE/-fPIC flag on either side (the compiler's default applies), so that the
  # precompiled header of pf_test_support is valid here.
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE OFF)
  target_precompile_headers(${name} REUSE_FROM pf_test_support)
  # Labelled by program, so that a run can pick programs (scripts/tsan: ctest -L).
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS ${name})
endfunction()

add_library(pf_test_support STATIC support/test_data.cpp)
target_link_libraries(pf_test_support PUBLIC pf::pointcloud GTest::gtest)
target_compile_definitions(pf_test_support PRIVATE ${PF_TEST_DEFINITIONS})
target_link_libraries(pf_test_support PRIVATE pointfan_warnings)
set_target_properties(pf_test_support PROPERTIES POSITION_INDEPENDENT_CODE OFF)
# GoogleTest, Eigen and nlohmann-json are parsed once for the ~50 test programs, which reuse
# this precompiled header (same flags: every test links pointfan_warnings too).
target_precompile_headers(pf_test_support PRIVATE <gtest/gtest.h> <Eigen/Core> <Eigen/Geometry>
                          <nlohmann/json.hpp> <filesystem> <random> <string> <vector>)

pf_add_test(support_test_data_test SOURCES support/test_data_test.cpp LIBS pf::pointcloud)
# The keys every benchmark's JSON carries (bench/bench_report.h, header-only).
pf_add_test(bench_report_test SOURCES bench/bench_report_test.cpp
            LIBS pf::pointcloud nlohmann_json::nlohmann_json)

add_subdirectory(pointcloud)
add_subdirectory(cli)
# Python tests of scripts/figures and scripts/bench_envelope.py (no C++ target).
add_subdirectory(figures)
if(PF_WITH_REGISTRATION)
  add_subdirectory(registration)
endif()
if(PF_WITH_BASELINES)
  add_subdirectory(baselines)
endif()
if(PF_WITH_EVAL)
  add_subdirectory(eval)
endif()
# The report's viewer in headless Chromium (fixtures from evaluate, render and reconstruct).
if(PF_WITH_EVAL AND PF_WITH_BASELINES)
  add_subdirectory(browser)
endif()
