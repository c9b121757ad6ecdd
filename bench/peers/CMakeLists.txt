# The peer comparison (README.md here): pointcal's side as a small tool;
# the peers themselves are Octave and Python scripts beside it.
get_property(libraries GLOBAL PROPERTY POINTCAL_LIBRARIES)
add_executable(peers_pointcal peers_pointcal.cpp)
target_link_libraries(peers_pointcal PRIVATE ${libraries})
target_compile_options(peers_pointcal PRIVATE -Wall -Wextra -Wpedantic)

# The quick comparison on the sample dataset (agreement to 1e-8 rad; about
# 10 s). Skipped (exit 77) where octave-cli with optim or scipy is missing.
add_test(NAME peers.sample_agreement
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run.sh --quick --build ${PROJECT_BINARY_DIR}
                 --out ${CMAKE_CURRENT_BINARY_DIR}/quick)
set_tests_properties(peers.sample_agreement PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
