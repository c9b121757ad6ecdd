# One GoogleTest executable per file test_*.cpp; each links every pointcal
# library so that a test file never has to be registered by hand.
include(GoogleTest)
get_property(libraries GLOBAL PROPERTY POINTCAL_LIBRARIES)
find_package(orocos_kdl QUIET)
# kdl_parser (Debian libkdl-parser-dev) builds KDL trees from URDF files, the
# second implementation of the URDF tests; its pkg-config file asks for ROS
# packages Debian does not ship, so the library is found directly.
find_library(POINTCAL_KDL_PARSER_LIBRARY kdl_parser)
find_path(POINTCAL_KDL_PARSER_INCLUDE_DIR kdl_parser/kdl_parser.hpp)
# The project's shared folder (real recordings and models, e.g.
# real/mukca/urdf/panda.urdf); the tests that need it skip when it is absent.
set(POINTCAL_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "the project's shared folder beside the repository")
file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# Test files that `make sanitize` (the ASan/UBSan pass of `make test`) skips,
# each with its reason; they carry the ctest label no_sanitizer.
set(no_sanitizer_tests
  # whole `pointcal simulate` sessions, killed (SIGKILL, in-process abort) and
  # resumed, compared with an uninterrupted run: 15 min wall under ASan (2 shared cores)
  # (SimulateResume.KilledWithSigkill... alone ~10 min, near its 600 s timeout)
  test_app_resume
  # 192 full-size (1280x1024) colour renders and detections: over 7 min under
  # ASan on the idle 2-core machine, near the same timeout; the colour path's
  # other tests (test_sim_colour_frames, test_app_colour) stay in the pass
  test_vision_colour_spot
  # 200 full-model PSD solves on the UR10 truth (45 s here, several minutes
  # under ASan); the same solver path runs under the sanitizers in
  # test_solver_psd_full (IRB 120, 60 trials)
  test_solver_psd_full_ur10)
# tests/support/: the default cell built in code, the aligned-pose generator,
# the robots and the KDL chain, for the tests and the benchmarks alike.
add_library(pointcal_test_support INTERFACE)
target_include_directories(pointcal_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(pointcal_test_support INTERFACE pointcal::kinematics pointcal::servo)
# pointcal_test_programs: what ctest runs (every test executable, the
# pointcal binary, and bench/peers' peers_pointcal), without the benchmarks:
# `make test` builds only this.
add_custom_target(pointcal_test_programs)
foreach(source ${test_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  add_dependencies(pointcal_test_programs ${name})
  # Ceres explicitly: the auto-diff tests include ceres/jet.h whatever the libraries link.
  target_link_libraries(${name} PRIVATE ${libraries} Ceres::ceres GTest::gtest GTest::gtest_main pointcal_test_support)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    POINTCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    POINTCAL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(orocos_kdl_FOUND)
    target_link_libraries(${name} PRIVATE ${orocos_kdl_LIBRARIES})
    target_include_directories(${name} PRIVATE ${orocos_kdl_INCLUDE_DIRS})
    target_compile_definitions(${name} PRIVATE POINTCAL_HAVE_KDL=1)
    if(POINTCAL_KDL_PARSER_LIBRARY AND POINTCAL_KDL_PARSER_INCLUDE_DIR)
      target_link_libraries(${name} PRIVATE ${POINTCAL_KDL_PARSER_LIBRARY})
      target_include_directories(${name} PRIVATE ${POINTCAL_KDL_PARSER_INCLUDE_DIR})
      target_compile_definitions(${name} PRIVATE POINTCAL_HAVE_KDL_PARSER=1)
    endif()
  endif()
  target_compile_definitions(${name} PRIVATE POINTCAL_SHARED_DIR="${POINTCAL_SHARED_DIR}")
  # Some tests run the command line binary: build it first.
  if(TARGET pointcal)
    add_dependencies(${name} pointcal)
  endif()
  if(name IN_LIST no_sanitizer_tests)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS no_sanitizer)
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endforeach()
