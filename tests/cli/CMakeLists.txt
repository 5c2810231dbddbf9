# End-to-end tests of the `pointfan` program: run it as a user does and check exit codes,
# messages, JSON keys and that failed runs leave no output behind.
# Tests of commands that need a module beyond the core are left out of builds without it.
set(PF_TEST_NEEDS_reconstruct_commands baselines)
set(PF_TEST_NEEDS_eval_commands eval)
set(PF_TEST_NEEDS_merge_commands registration)
set(PF_TEST_NEEDS_demo_commands registration eval baselines)
set(PF_TEST_NEEDS_table1_commands baselines)
set(PF_TEST_NEEDS_sweep_commands registration eval baselines)
set(PF_TEST_NEEDS_figures_commands registration eval)
set(PF_TEST_NEEDS_report_commands eval baselines)
# The program's own parts, linked with its objects (apps/pointfan/CMakeLists.txt: pointfan_cli):
# the exit codes, and child processes run against a helper standing in for `pointfan`.
set(PF_CLI_OBJECTS $<TARGET_OBJECTS:pointfan_cli>)
set(PF_CLI_GENERATED ${PROJECT_BINARY_DIR}/apps/pointfan/generated-core)
set(PF_CLI_LIBS pf::pointcloud CLI11::CLI11 nlohmann_json::nlohmann_json TBB::tbb Threads::Threads)
add_executable(pf_child_helper child_helper.cpp ${PF_CLI_OBJECTS})
target_include_directories(pf_child_helper PRIVATE ${PF_CLI_GENERATED})
target_link_libraries(pf_child_helper PRIVATE ${PF_CLI_LIBS} pointfan_warnings)
set_target_properties(pf_child_helper PROPERTIES POSITION_INDEPENDENT_CODE OFF)
pf_add_test(cli_exit_status_test SOURCES exit_status_test.cpp
            ${PROJECT_SOURCE_DIR}/apps/pointfan/exit_status.cpp LIBS pf::pointcloud)
pf_add_test(cli_subprocess_test SOURCES subprocess_test.cpp ${PF_CLI_OBJECTS} LIBS ${PF_CLI_LIBS})
target_include_directories(cli_subprocess_test PRIVATE ${PF_CLI_GENERATED})
target_compile_definitions(cli_subprocess_test PRIVATE PF_CHILD_HELPER="$<TARGET_FILE:pf_child_helper>")
add_dependencies(cli_subprocess_test pf_child_helper)

# The programs' operator new (apps/pointfan/huge_pages.cpp), linked as they link it.
pf_add_test(cli_huge_pages_test SOURCES huge_pages_test.cpp $<TARGET_OBJECTS:pointfan_huge_pages>
            LIBS pf::pointcloud)

foreach(t cli io_commands bad_input interrupt fans_commands smooth_commands reduce_commands
          reconstruct_commands eval_commands merge_commands table1_commands demo_commands
          modelling_commands sweep_commands figures_commands report_commands)
  set(available TRUE)
  foreach(module ${PF_TEST_NEEDS_${t}})
    if(NOT TARGET pf::${module})
      set(available FALSE)
    endif()
  endforeach()
  if(available)
    pf_add_test(cli_${t}_test SOURCES ${t}_test.cpp run_pointfan.cpp
                LIBS pf::pointcloud nlohmann_json::nlohmann_json)
    target_compile_definitions(cli_${t}_test PRIVATE PF_POINTFAN="$<TARGET_FILE:pointfan>"
                                                     PF_CHILD_HELPER="$<TARGET_FILE:pf_child_helper>")
    add_dependencies(cli_${t}_test pointfan pf_child_helper)  # pointfan brings pointfan-modules
  endif()
endforeach()
# writeViewer (apps/pointfan/viewer.h): files, counts, decimation, bad input (the page itself:
# tests/browser/).
pf_add_test(cli_viewer_test SOURCES viewer_test.cpp LIBS pointfan_viewer)
