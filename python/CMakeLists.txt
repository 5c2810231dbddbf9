# The Python module `pointfan`: the C++ extension `_pointfan` (pybind11) plus the pure-Python
# package python/pointfan/ (tiling and the Dask driver). At build time the package is assembled
# in ${CMAKE_CURRENT_BINARY_DIR}/pointfan, so that `PYTHONPATH=BUILD/python /usr/bin/python3 -c
# "import pointfan"` works from the build tree; `cmake --install` puts it into the interpreter's
# dist-packages (Debian) folder.
find_package(pybind11 CONFIG REQUIRED)

set(PF_PYTHON_SOURCES src/module.cpp src/cloud.cpp src/algorithms.cpp src/tiles.cpp src/ply.cpp)
pybind11_add_module(_pointfan ${PF_PYTHON_SOURCES})
target_include_directories(_pointfan PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(_pointfan PRIVATE pf::pointcloud TBB::tbb pointfan_warnings)
foreach(module baselines eval)
  if(TARGET pf::${module})
    target_link_libraries(_pointfan PRIVATE pf::${module})
    string(TOUPPER ${module} PF_MODULE_UPPER)
    target_compile_definitions(_pointfan PRIVATE PF_HAVE_${PF_MODULE_UPPER}=1)
  endif()
endforeach()

# The package in the build tree: the extension is built straight into it, the .py files are
# copied there whenever they change.
set(PF_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/pointfan)
set_target_properties(_pointfan PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PF_PYTHON_PACKAGE_DIR})
set(PF_PYTHON_FILES __init__.py machine.py tiling.py distributed.py)
set(PF_PYTHON_COPIES)
foreach(file ${PF_PYTHON_FILES})
  add_custom_command(
    OUTPUT ${PF_PYTHON_PACKAGE_DIR}/${file}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/pointfan/${file}
            ${PF_PYTHON_PACKAGE_DIR}/${file}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pointfan/${file}
    COMMENT "pointfan package: ${file}")
  list(APPEND PF_PYTHON_COPIES ${PF_PYTHON_PACKAGE_DIR}/${file})
endforeach()
add_custom_target(pointfan_python_files ALL DEPENDS ${PF_PYTHON_COPIES})
add_dependencies(_pointfan pointfan_python_files)

# Installed into the Debian interpreter's package folder: lib/python3/dist-packages under the
# prefix /usr (where Debian's own packages go), lib/python3.X/dist-packages under any other
# prefix (/usr/local/lib/python3.11/dist-packages is on Debian's sys.path).
if(NOT DEFINED PF_PYTHON_INSTALL_DIR)
  if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
    set(PF_PYTHON_INSTALL_DIR lib/python3/dist-packages)
  else()
    execute_process(
      COMMAND ${PYTHON_EXECUTABLE} -c "import sys; print('%d.%d' % sys.version_info[:2])"
      OUTPUT_VARIABLE PF_PYTHON_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE)
    set(PF_PYTHON_INSTALL_DIR lib/python${PF_PYTHON_VERSION}/dist-packages)
  endif()
endif()
install(TARGETS _pointfan LIBRARY DESTINATION ${PF_PYTHON_INSTALL_DIR}/pointfan)
foreach(file ${PF_PYTHON_FILES})
  install(FILES pointfan/${file} DESTINATION ${PF_PYTHON_INSTALL_DIR}/pointfan)
endforeach()
