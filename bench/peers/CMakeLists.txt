# The peer comparison (README.md here): pointcal's side as a small tool;
# the peers themselves are Octave and Python scripts beside it.
get_property(libraries GLOBAL PROPERTY POINTCAL_LIBRARIES)
add_executable(peers_pointcal peers_pointcal.cpp)
target_link_libraries(peers_pointcal PRIVATE ${libraries})
target_compile_options(peers_pointcal PRIVATE -Wall -Wextra -Wpedantic)
if(TARGET pointcal_test_programs)
  add_dependencies(pointcal_test_programs peers_pointcal)  # the ctest below runs it
endif()

# The quick comparison on the sample dataset, and on the sample with `reads`
# (agreement to 1e-8 rad; about 20 s). Skipped (exit 77) where octave-cli with optim or scipy is missing.
add_test(NAME peers.sample_agreement
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run.sh --quick --build ${PROJECT_BINARY_DIR}
                 --out ${CMAKE_CURRENT_BINARY_DIR}/quick)
set_tests_properties(peers.sample_agreement PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
