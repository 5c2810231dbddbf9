# The report's viewer and page in headless Chromium (Debian's chromium, software WebGL), driven
# over the DevTools protocol on a pipe by a stdlib client (cdp.py). Skipped with a message when
# /usr/bin/chromium is missing. The fixtures are made by the real CLI (sample, fans, reconstruct,
# evaluate, render) and by pf_write_viewer, which calls writeViewer.
add_executable(pf_write_viewer write_viewer.cpp)
target_link_libraries(pf_write_viewer PRIVATE pointfan_viewer pointfan_warnings)
set_target_properties(pf_write_viewer PROPERTIES POSITION_INDEPENDENT_CODE OFF)
# Its own --basetemp: pytest prunes old folders under the shared /tmp/pytest-of-USER, which another
# pytest run could do to this one's.
add_test(NAME browser_viewer_test
         COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
                 --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest-tmp ${CMAKE_CURRENT_SOURCE_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(browser_viewer_test PROPERTIES LABELS browser TIMEOUT 600
  ENVIRONMENT "PF_POINTFAN=$<TARGET_FILE:pointfan>;PF_WRITE_VIEWER=$<TARGET_FILE:pf_write_viewer>;PF_DEFAULT_DATA_DIR=${PF_DEFAULT_DATA_DIR}")
