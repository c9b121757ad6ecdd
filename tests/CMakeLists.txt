# One GoogleTest executable per file test_*.cpp; each links every pointcal
# library so that a test file never has to be registered by hand. (One
# executable per folder was measured and is slower: docs/PERFORMANCE.md,
# "Build and test time".)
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
# Tests that `make sanitize` (the ASan/UBSan pass CI runs after `make test`)
# skips, as GoogleTest filter patterns, each with its reason and, where the
# test is a heavier run of code the pass still executes, the tests that keep
# that code under the sanitizers. They carry the ctest label no_sanitizer and
# run in `make test` as every other test does. A sanitizer finds a bad read
# the first time the code runs, not the 200th: the statistical loops repeat
# one solve, whose every line runs in the lighter tests named. A pattern
# that matches nothing (a test renamed) fails NoSanitizerPatterns.EachNamesATest
# (below); `ctest -N -L no_sanitizer` in build/ lists what is skipped.
set(no_sanitizer_tests
  # whole `pointcal simulate` sessions, killed (SIGKILL, in-process abort) and
  # resumed, compared with an uninterrupted run: 15 min wall under ASan (2 shared cores)
  # (SimulateResume.KilledWithSigkill... alone ~10 min, near its 600 s timeout)
  "SimulateResume.*"
  # 192 full-size (1280x1024) colour renders and detections: over 7 min under
  # ASan on the idle 2-core machine, near the same timeout (the same file's
  # LaserChannel.* and LaserSpotColour.* stay in the pass)
  "ColourFrames.*"
  # renders and detects colour frames with lamps and glints (149 s under
  # ASan); colour rendering and detection stay in the pass through
  # SimColourFrames.GreyStaysGrey... and ServoSession.AlignsOnTheColourFrames...
  "SimColourFrames.VisionFindsTheTrueSpotAndPoseWithLampsAndGlints"
  # `pointcal simulate` of the colour cell, 20 poses of colour frames (430 s
  # under ASan, near the command's 540 s limit), then `calibrate`, and
  # `detect` on its folder of frames; the colour session stays in the pass
  # through ServoSession.AlignsOnTheColourFramesOfARedLaser (two poses, in
  # process), `detect` through DetectImages.*, `calibrate` through every
  # other command test
  "ColourSession.*"
  # four sessions with random device faults and a bad fixture estimate,
  # checking every command against the limits (165 s under ASan); the
  # faults' every path stays in the pass through SessionFaults.* and the
  # other ServoSession tests
  "ServoSession.NoCommandLeavesTheLimitsUnderRandomFaults"
  # 200 full-model PSD solves on the UR10 truth (45 s here, several minutes
  # under ASan), and the same truth through both models; the same solver
  # path runs in the pass in PsdFullModel.* (and the table check,
  # Ur10FactoryCalibration.TheStoredTable..., stays)
  "Ur10FactoryCalibration.MonteCarlo*" "Ur10FactoryCalibration.OffsetsAlone*"
  # Monte Carlo loops (60-200 solves each, 50-165 s under ASan) whose
  # assertion is the distribution of error/sigma; one solve of each model
  # stays in the pass: PsdFullModel.PosesItDidNotSee..., ContactSolve.*,
  # ContactFullModel.APlacementItDidNotSee... and CalibratedUrdfReadByKdl...
  "PsdFullModel.MonteCarlo*" "ContactFullModel.MonteCarlo*" "ContactSolve.MonteCarlo*"
  # the verdict on many clean cells, the held-out test on each (135-213 s
  # under ASan); the verdict's every branch stays in the pass through the
  # other SolverVerdict tests (each a cell with one fault, and the held-out
  # closed form)
  "SolverVerdict.CleanCells*"
  # a UR10 session with its factory link errors, calibrated with both models
  # (156 s under ASan); sessions of other robots stay through
  # Robots/OtherRobot.*, the full model through the command through
  # CalibrateUrdfRobot.ModelFull* and CalibrateDhRobot.*
  "OtherRobotSession.Ur10WithItsFactoryLinkErrorsCalibratesOnlyWithTheFullModel")
list(JOIN no_sanitizer_tests ":" no_sanitizer_filter)
# tests/support/: the default cell built in code, the aligned-pose generator,
# the robots and the KDL chain, for the tests and the benchmarks alike.
add_library(pointcal_test_support INTERFACE)
target_include_directories(pointcal_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(pointcal_test_support INTERFACE pointcal::kinematics pointcal::servo)
# pointcal_test_programs: what ctest runs (every test executable, the
# pointcal binary, and bench/peers' peers_pointcal), without the benchmarks:
# `make test` builds only this.
add_custom_target(pointcal_test_programs)
set(test_executables)  # for NoSanitizerPatterns.EachNamesATest (below)
# One precompiled header for every test file (POINTCAL_PCH): GoogleTest,
# Eigen and the standard headers they all include, built once with the
# first test and reused by the others (their compile flags are the same).
# Only outside headers: a test that forgets to include a pointcal header
# still fails to compile. docs/PERFORMANCE.md, "Build and test time".
set(test_pch_owner)
foreach(source ${test_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  # GCC 12 warns that std::string's inlined memcpy overflows its small
  # buffer once the string header comes precompiled (a false positive of
  # -Wstringop-overflow on libstdc++'s own code, in 4 test files).
  target_compile_options(${name} PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-overflow>)
  if(POINTCAL_PCH)
    if(test_pch_owner)
      target_precompile_headers(${name} REUSE_FROM ${test_pch_owner})
    else()
      set(test_pch_owner ${name})
      target_precompile_headers(${name} PRIVATE <gtest/gtest.h> <Eigen/Dense> <Eigen/Geometry> <algorithm> <cmath>
                                <filesystem> <functional> <map> <memory> <optional> <sstream> <string> <vector>)
    endif()
  endif()
  list(APPEND test_executables $<TARGET_FILE:${name}>)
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
  # Twice: the tests outside the list, then those in it with their label.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-${no_sanitizer_filter}"
                       PROPERTIES TIMEOUT 600)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${no_sanitizer_filter}"
                       PROPERTIES TIMEOUT 600 LABELS no_sanitizer)
endforeach()
# ctest -j2 starts the longest tests first when it knows their times, which
# it keeps in Testing/Temporary/CTestCostData.txt after every run. A fresh
# build has none, and ran the tests in file order: the 47 s colour-frame test
# started among the last and ran alone at the end (ctest 165 s against 135 s
# with the times known). ctest-cost-data.txt holds the tests that took 2 s or
# more in one run of make test (name, runs, seconds; no comments: ctest stops
# reading at a short line); it seeds a build directory that has no times of
# its own and is never copied over them. A test not in it runs after those.
set(ctest_cost_data ${PROJECT_BINARY_DIR}/Testing/Temporary/CTestCostData.txt)
if(NOT EXISTS ${ctest_cost_data})
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/ctest-cost-data.txt ${ctest_cost_data} COPYONLY)
endif()
# Every pattern of no_sanitizer_tests names at least one test.
add_test(NAME NoSanitizerPatterns.EachNamesATest
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_no_sanitizer_patterns.sh "${no_sanitizer_filter}" ${test_executables})
