# scripts/figures writes the README's figures from the benchmarks' JSON (docs/figures/): these
# tests need no build. They run Debian's interpreter, /usr/bin/python3, which has pytest (the
# python3 on PATH may not: ../shared/BUILD-NOTES.md).
# The generator on fixtures: blocks replaced, --check, missing JSON or keys, idempotence, the
# envelope of scripts/bench_envelope.py.
add_test(NAME figures_generator_test
         COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
# The README as committed is what the committed JSON gives (fails with a diff, or naming the
# JSON that is missing from docs/figures/).
add_test(NAME figures_readme_check
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/figures --check
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(figures_generator_test figures_readme_check PROPERTIES LABELS figures TIMEOUT 300)
