# One Google Benchmark executable per file bench_*.cpp (run them by hand or
# with `make bench`; they are not tests).
find_package(benchmark REQUIRED)
find_package(orocos_kdl QUIET)
get_property(libraries GLOBAL PROPERTY POINTCAL_LIBRARIES)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${bench_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  # pointcal_test_support: the cell and aligned-pose generator the tests use too (tests/support/).
  target_link_libraries(${name} PRIVATE ${libraries} benchmark::benchmark pointcal_test_support)
  target_compile_definitions(${name} PRIVATE POINTCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(orocos_kdl_FOUND)
    target_link_libraries(${name} PRIVATE ${orocos_kdl_LIBRARIES})
    target_include_directories(${name} PRIVATE ${orocos_kdl_INCLUDE_DIRS})
    target_compile_definitions(${name} PRIVATE POINTCAL_HAVE_KDL=1)
  endif()
endforeach()
add_subdirectory(peers)

# The fault soak (a plain program, not a Google Benchmark): scripts/soak-faults.sh runs it.
add_executable(soak_faults soak_faults.cpp)
target_link_libraries(soak_faults PRIVATE ${libraries})
target_compile_definitions(soak_faults PRIVATE POINTCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
