# End-to-end tests of the `pointfan` program: run it as a user does and check exit codes,
# messages, JSON keys and that failed runs leave no output behind.
# Tests of commands that need a module beyond the core are left out of builds without it.
set(PF_TEST_NEEDS_reconstruct_commands baselines)
set(PF_TEST_NEEDS_eval_commands eval)
set(PF_TEST_NEEDS_merge_commands registration)
set(PF_TEST_NEEDS_demo_commands registration eval baselines)
set(PF_TEST_NEEDS_table1_commands baselines)
foreach(t cli io_commands bad_input interrupt fans_commands smooth_commands reduce_commands
          reconstruct_commands eval_commands merge_commands table1_commands demo_commands
          modelling_commands)
  set(available TRUE)
  foreach(module ${PF_TEST_NEEDS_${t}})
    if(NOT TARGET pf::${module})
      set(available FALSE)
    endif()
  endforeach()
  if(available AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}_test.cpp)
    pf_add_test(cli_${t}_test SOURCES ${t}_test.cpp run_pointfan.cpp
                LIBS pf::pointcloud nlohmann_json::nlohmann_json)
    target_compile_definitions(cli_${t}_test PRIVATE PF_POINTFAN="$<TARGET_FILE:pointfan>")
    add_dependencies(cli_${t}_test pointfan)  # which brings pointfan-modules
  endif()
endforeach()
