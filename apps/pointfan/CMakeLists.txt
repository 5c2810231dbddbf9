# The `pointfan` command-line program: one file per command (cmd_NAME.cpp), on top of every module.
set(PF_COMMANDS info convert sample fans normals smooth reduce refine edit filter csg scan merge
                reconstruct render evaluate table1 demo)
set(PF_COMMAND_SOURCES)
set(PF_COMMANDS_INC "")
# Commands that need a module beyond the core are left out of builds without it (asan preset).
set(PF_NEEDS_merge registration)
set(PF_NEEDS_reconstruct baselines)
set(PF_NEEDS_scan eval)
set(PF_NEEDS_render eval)
set(PF_NEEDS_evaluate eval)
set(PF_NEEDS_demo registration eval)
foreach(cmd ${PF_COMMANDS})
  set(available TRUE)
  foreach(module ${PF_NEEDS_${cmd}})
    if(NOT TARGET pf::${module})
      set(available FALSE)
    endif()
  endforeach()
  # Commands being written in parallel are added as soon as their source exists.
  if(available AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_${cmd}.cpp)
    list(APPEND PF_COMMAND_SOURCES cmd_${cmd}.cpp)
    string(APPEND PF_COMMANDS_INC "PF_COMMAND(${cmd})\n")
  endif()
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/apps/pointfan/commands.inc
     CONTENT "${PF_COMMANDS_INC}")

add_executable(pointfan main.cpp cli.cpp subprocess.cpp report.cpp ${PF_COMMAND_SOURCES})
target_include_directories(pointfan PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
# Every command includes CLI11 and nlohmann-json, both header-only and slow to parse (~40 s a
# file on this machine): parsed once, as a precompiled header.
target_precompile_headers(pointfan PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp> <Eigen/Core>
                          <Eigen/Geometry> <filesystem> <string> <vector>)
target_compile_definitions(pointfan PRIVATE PF_VERSION="${PROJECT_VERSION}"
                                            PF_DEFAULT_DATA_DIR="${PF_DEFAULT_DATA_DIR}")
target_link_libraries(pointfan PRIVATE pf::pointcloud CLI11::CLI11 nlohmann_json::nlohmann_json
                                       TBB::tbb Threads::Threads pointfan_warnings)
foreach(module registration baselines eval)
  if(TARGET pf::${module})
    target_link_libraries(pointfan PRIVATE pf::${module})
  endif()
endforeach()
install(TARGETS pointfan RUNTIME DESTINATION bin)
