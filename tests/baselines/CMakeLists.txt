# tests/baselines/X_test.cpp tests baselines/X.h.
pf_add_test(baselines_reconstruction_test SOURCES reconstruction_test.cpp settings_test.cpp LIBS pf::baselines TBB::tbb)
pf_add_test(baselines_mesh_repair_test SOURCES mesh_repair_test.cpp LIBS pf::baselines)
