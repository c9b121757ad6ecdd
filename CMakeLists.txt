cmake_minimum_required(VERSION 3.25)
project(pointcal VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

# ccache, where installed (scripts/install-deps.sh installs it): a second
# build directory or worktree of the same tree recompiles only what differs.
find_program(POINTCAL_CCACHE ccache)
# With precompiled headers (below) ccache caches only when told that the
# header's macros and time stamps may be ignored (its "sloppiness"), and a
# clang header must carry no time stamp.
if(POINTCAL_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(ccache_launcher ${CMAKE_COMMAND} -E env CCACHE_SLOPPINESS=pch_defines,time_macros ${POINTCAL_CCACHE})
  set(CMAKE_C_COMPILER_LAUNCHER ${ccache_launcher})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${ccache_launcher})
  add_compile_options("$<$<COMPILE_LANG_AND_ID:CXX,Clang>:SHELL:-Xclang -fno-pch-timestamp>")
endif()

# Link only the shared libraries a program uses (Debian's g++ does by
# default, clang++ does not): a test program that loaded all of OpenCV's
# took 0.3 s to start instead of 0.03 s.
add_link_options(LINKER:--as-needed)

# Precompiled headers for the test files and the command files (CMake's
# target_precompile_headers): about 15-25 % of their compile time.
option(POINTCAL_PCH "Precompile the headers the test and command files share" ON)
option(POINTCAL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(POINTCAL_BUILD_BENCH "Build the benchmarks in bench/" ON)
if(POINTCAL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # Eigen trusts glibc's malloc to be 16-byte aligned except under ASan,
  # where it switches to its own offset-storing allocator. libceres (from
  # Debian, not instrumented) keeps the plain one, and the dynamic linker
  # merges both sides' Eigen template instances, so a block allocated by one
  # scheme was freed by the other (ASan: bad-free in BDCSVD under
  # ceres::Covariance). Keep the uninstrumented choice; with assertions on,
  # Eigen checks that every malloc result is aligned.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
# libFuzzer build (`make fuzz`, clang only): every library instrumented for
# coverage and checked by ASan/UBSan; only the harnesses in tests/fuzz/ are defined.
option(POINTCAL_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang)" OFF)
if(POINTCAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "POINTCAL_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang)")
  endif()
  # -O1 and line tables: the instrumented build compiles in half the time and still fuzzes fast.
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O1 -gline-tables-only -DNDEBUG" CACHE STRING "" FORCE)
  set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O1 -gline-tables-only -DNDEBUG" CACHE STRING "" FORCE)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Every dependency comes from Debian's packages (scripts/install-deps.sh).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(apriltag REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)

include(cmake/pointcal_library.cmake)

if(POINTCAL_FUZZ)
  # Only what the parsers and `detect` need.
  add_subdirectory(kinematics)
  add_subdirectory(records)
  add_subdirectory(vision)
  add_subdirectory(datasets)
  add_subdirectory(tests/fuzz)
  return()
endif()

# One library target per folder, in pipeline order (docs/ARCHITECTURE.md section 3):
# a folder may depend only on those listed before it.
set(POINTCAL_LAYERS kinematics records solver vision servo datasets sim validation drivers app)
foreach(dir ${POINTCAL_LAYERS})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
include(cmake/pointcal_layering.cmake)
pointcal_check_layering(ORDER ${POINTCAL_LAYERS} NO_IMAGING kinematics records solver)

enable_testing()
add_subdirectory(tests)
if(POINTCAL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
