# Modelling benchmark (Linsen 2001, Section 6): an edit and a filter on a 1,000,000-point
# hierarchy, CSG of two 500,000-point clouds. Plain program printing one JSON object; only the
# core is linked.
add_executable(modelling_bench modelling_bench.cpp $<TARGET_OBJECTS:pointfan_huge_pages>)
target_link_libraries(modelling_bench PRIVATE pf::pointcloud TBB::tbb nlohmann_json::nlohmann_json
                      CLI11::CLI11 pointfan_warnings)
target_compile_definitions(modelling_bench PRIVATE PF_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
