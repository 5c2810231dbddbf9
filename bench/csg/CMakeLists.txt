# CSG classifier benchmark (Linsen 2001, Section 6.3): the tree walk and the ray votes of
# `pointfan csg` against the true inside/outside on spheres, a torus and the bunny. Plain program
# printing one JSON object (and the README's table on stderr); only the core is linked.
add_executable(csg_classifier_bench csg_classifier_bench.cpp $<TARGET_OBJECTS:pointfan_huge_pages>)
target_link_libraries(csg_classifier_bench PRIVATE pf::pointcloud TBB::tbb
                      nlohmann_json::nlohmann_json CLI11::CLI11 pointfan_warnings)
target_compile_definitions(csg_classifier_bench PRIVATE PF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
