# bench/fans: the fan pipeline against CGAL (jet normals + MST orientation) and CloudCompare.
# The CGAL peer is a program of its own (CGAL is linked here only), timed as a whole process by
# run.py together with `pointfan fans` and CloudCompare.
find_package(CGAL QUIET)
if(CGAL_FOUND)
  include(CGAL_TBB_support)
  include(CGAL_Eigen3_support)  # jet fitting needs Eigen's SVD
  # The programs' operator new, as `pointfan` has it: one allocator for both processes.
  add_executable(cgal_normals_peer cgal_normals_peer.cpp $<TARGET_OBJECTS:pointfan_huge_pages>)
  target_link_libraries(cgal_normals_peer PRIVATE CGAL::CGAL CGAL::Eigen3_support CLI11::CLI11)
  if(TARGET CGAL::TBB_support)
    target_link_libraries(cgal_normals_peer PRIVATE CGAL::TBB_support)
  endif()
endif()
