# The `pointfan` command-line program: one file per command (cmd_NAME.cpp), on top of every module.
#
# Two executables share the commands' code:
#   pointfan          the core commands (pf::pointcloud only): starts in ~20 ms with ~5 MB;
#   pointfan-modules  every command, linking registration (PCL, OpenCV), baselines (CGAL, PCL,
#                     Open3D) and eval (Embree, OpenCV).
# `pointfan` runs a module command (merge, reconstruct, scan, ...) by exec'ing pointfan-modules
# beside it with the same arguments (same process, same exit code; 127 when it cannot be
# started); it answers --help (listing the module commands with their lines from
# module_commands.h) and --version itself. Loading
# PCL, VTK and Open3D costs ~0.7 s and ~115 MB at every start, which would otherwise be paid by
# `pointfan fans` on a 37,706-point cloud that takes 0.1 s (bench/fans/run.py).
set(PF_COMMANDS info convert sample fans normals smooth reduce refine edit filter csg scan merge
                reconstruct render evaluate table1 demo sweep figures report)
# Commands that need a module beyond the core; left out of builds without it (asan preset).
set(PF_NEEDS_merge registration)
set(PF_NEEDS_reconstruct baselines)
set(PF_NEEDS_scan eval)
set(PF_NEEDS_render eval)
set(PF_NEEDS_evaluate eval)
set(PF_NEEDS_demo registration eval)
set(PF_SOURCES_demo demo_pipeline.cpp demo_report.cpp demo_geometry.cpp)  # beside cmd_demo.cpp
# report: the page of report and demo (demo needs what report needs, so it has these sources);
# its template embedded at build time (report_templates.h says why).
set(PF_NEEDS_report eval)
set(PF_REPORT_TEMPLATES ${CMAKE_CURRENT_SOURCE_DIR}/templates/report.html.mustache)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/report_templates.cpp
  COMMAND ${CMAKE_COMMAND} -DIN=${PF_REPORT_TEMPLATES}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/report_templates.cpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/templates/embed.cmake
  DEPENDS ${PF_REPORT_TEMPLATES} ${CMAKE_CURRENT_SOURCE_DIR}/templates/embed.cmake
  COMMENT "Embedding the report's page template")
set(PF_SOURCES_report report_inputs.cpp report_summary.cpp report_sections.cpp report_page.cpp
                      report_viewer.cpp
                      ${CMAKE_CURRENT_BINARY_DIR}/report_templates.cpp)
# table1 needs no module itself (it runs the methods as child processes), but it is a job for
# the full program: it lists the baselines it times.
set(PF_NEEDS_table1 baselines)
# sweep, like table1, runs every step as a child process: scan, merge, the baselines, evaluate.
set(PF_NEEDS_sweep registration baselines eval)
# sweep: beside cmd_sweep.cpp, demo_geometry.cpp (built with demo); line_plot.cpp is shared.
set(PF_NEEDS_figures registration eval)  # the paper's figures, made by the library calls
set(PF_SOURCES_figures paper_figures_images.cpp paper_figures_page.cpp paper_figures_section3.cpp
                       paper_figures_section5.cpp paper_figures_section6.cpp)
set_source_files_properties(cmd_figures.cpp PROPERTIES COMPILE_DEFINITIONS
                            PF_SHARED_DATA_DIR="${PF_SHARED_DATA_DIR}")

set(PF_CORE_COMMANDS)
set(PF_MODULE_COMMANDS)
foreach(cmd ${PF_COMMANDS})
  set(available TRUE)
  foreach(module ${PF_NEEDS_${cmd}})
    if(NOT TARGET pf::${module})
      set(available FALSE)
    endif()
  endforeach()
  if(NOT available)
    continue()
  endif()
  if(PF_NEEDS_${cmd})
    list(APPEND PF_MODULE_COMMANDS ${cmd})
  else()
    list(APPEND PF_CORE_COMMANDS ${cmd})
  endif()
endforeach()

# commands.inc (PF_COMMAND(name) per command of that executable) and forwarded.inc
# (PF_FORWARDED("name") per command the lean program hands to pointfan-modules).
function(pf_write_command_lists dir commands forwarded)
  set(text "")
  foreach(cmd ${commands})
    string(APPEND text "PF_COMMAND(${cmd})\n")
  endforeach()
  file(CONFIGURE OUTPUT ${dir}/apps/pointfan/commands.inc CONTENT "${text}")
  set(text "")
  foreach(cmd ${forwarded})
    string(APPEND text "PF_FORWARDED(\"${cmd}\")\n")
  endforeach()
  file(CONFIGURE OUTPUT ${dir}/apps/pointfan/forwarded.inc CONTENT "${text}")
endfunction()
set(PF_GENERATED_ALL ${CMAKE_CURRENT_BINARY_DIR}/generated-all)
set(PF_GENERATED_CORE ${CMAKE_CURRENT_BINARY_DIR}/generated-core)
pf_write_command_lists(${PF_GENERATED_ALL} "${PF_CORE_COMMANDS};${PF_MODULE_COMMANDS}" "")
pf_write_command_lists(${PF_GENERATED_CORE} "${PF_CORE_COMMANDS}" "${PF_MODULE_COMMANDS}")

set(PF_CORE_COMMAND_SOURCES)
foreach(cmd ${PF_CORE_COMMANDS})
  list(APPEND PF_CORE_COMMAND_SOURCES cmd_${cmd}.cpp ${PF_SOURCES_${cmd}})
endforeach()
set(PF_MODULE_COMMAND_SOURCES)
foreach(cmd ${PF_MODULE_COMMANDS})
  list(APPEND PF_MODULE_COMMAND_SOURCES cmd_${cmd}.cpp ${PF_SOURCES_${cmd}})
endforeach()

# What both programs share, compiled once. No -fPIE/-fPIC flag here or in the programs (the
# compiler's default applies), so that the programs' main.cpp can reuse the precompiled header.
add_library(pointfan_cli OBJECT cli.cpp exit_status.cpp subprocess.cpp report.cpp
                               report_table1.cpp line_plot.cpp neighbourhood_options.cpp
                               ${PF_CORE_COMMAND_SOURCES})
# The global operator new of the programs (large blocks on huge pages unless the kernel reports
# free pages to the host; POINTFAN_ALLOCATOR=system or huge-pages decides instead; see the file),
# also linked into the benchmarks and their in-project peer programs, so that they measure what
# the programs do and every process of a comparison has the same allocator.
add_library(pointfan_huge_pages OBJECT huge_pages.cpp)
target_link_libraries(pointfan_huge_pages PRIVATE pointfan_warnings)
set_target_properties(pointfan_cli PROPERTIES POSITION_INDEPENDENT_CODE OFF)
target_include_directories(pointfan_cli PRIVATE ${PF_GENERATED_ALL})
target_compile_definitions(pointfan_cli PRIVATE PF_VERSION="${PROJECT_VERSION}"
                                                PF_DEFAULT_DATA_DIR="${PF_DEFAULT_DATA_DIR}")
target_link_libraries(pointfan_cli PRIVATE pf::pointcloud CLI11::CLI11 nlohmann_json::nlohmann_json
                                           TBB::tbb Threads::Threads pointfan_warnings)
# Every command includes CLI11 and nlohmann-json, both header-only and slow to parse (~40 s a
# file on this machine): parsed once, as a precompiled header.
target_precompile_headers(pointfan_cli PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp> <Eigen/Core>
                          <Eigen/Geometry> <filesystem> <string> <vector>)

function(pf_add_program name generated)
  add_executable(${name} main.cpp ${ARGN} $<TARGET_OBJECTS:pointfan_cli>
                         $<TARGET_OBJECTS:pointfan_huge_pages>)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE OFF)
  target_precompile_headers(${name} REUSE_FROM pointfan_cli)
  target_include_directories(${name} PRIVATE ${generated})
  target_compile_definitions(${name} PRIVATE PF_VERSION="${PROJECT_VERSION}"
                                             PF_DEFAULT_DATA_DIR="${PF_DEFAULT_DATA_DIR}")
  target_link_libraries(${name} PRIVATE pf::pointcloud CLI11::CLI11 nlohmann_json::nlohmann_json
                                        TBB::tbb Threads::Threads pointfan_warnings)
  install(TARGETS ${name} RUNTIME DESTINATION bin)
endfunction()

# The report's 3D viewer (viewer.h), pf::pointcloud only. Its JS and CSS (viewer/) are embedded
# as string literals (viewer_assets.inc), so the build tree and an installed program write the
# same files; three.js is copied at run time from Debian's libjs-three (PF_THREE_JS_DIR).
set(PF_VIEWER_ASSETS ${CMAKE_CURRENT_BINARY_DIR}/viewer-assets)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS viewer/viewer.js viewer/viewer.css)
file(READ viewer/viewer.js PF_VIEWER_JS)
file(READ viewer/viewer.css PF_VIEWER_CSS)
file(WRITE ${PF_VIEWER_ASSETS}/viewer_assets.inc.new
     "constexpr const char* kViewerJs = R\"pfviewer(${PF_VIEWER_JS})pfviewer\";\n"
     "constexpr const char* kViewerCss = R\"pfviewer(${PF_VIEWER_CSS})pfviewer\";\n")
configure_file(${PF_VIEWER_ASSETS}/viewer_assets.inc.new
               ${PF_VIEWER_ASSETS}/apps/pointfan/viewer_assets.inc COPYONLY)
set(PF_THREE_JS_DIR /usr/share/javascript/three CACHE PATH "Debian's libjs-three (three.min.js)")
add_library(pointfan_viewer STATIC viewer.cpp)
set_target_properties(pointfan_viewer PROPERTIES POSITION_INDEPENDENT_CODE OFF)
target_include_directories(pointfan_viewer PRIVATE ${PF_VIEWER_ASSETS})
target_compile_definitions(pointfan_viewer PRIVATE PF_THREE_JS_DIR="${PF_THREE_JS_DIR}")
target_link_libraries(pointfan_viewer PUBLIC pf::pointcloud nlohmann_json::nlohmann_json
                      PRIVATE pointfan_warnings)

pf_add_program(pointfan ${PF_GENERATED_CORE})
if(PF_MODULE_COMMANDS)
  pf_add_program(pointfan-modules ${PF_GENERATED_ALL} ${PF_MODULE_COMMAND_SOURCES})
  target_link_libraries(pointfan-modules PRIVATE pointfan_viewer)
  foreach(module registration baselines eval)
    if(TARGET pf::${module})
      target_link_libraries(pointfan-modules PRIVATE pf::${module})
    endif()
  endforeach()
  # Whoever builds `pointfan` gets the program it hands module commands to.
  add_dependencies(pointfan pointfan-modules)
endif()
