# The `pointcal` command line. Each subcommand lives in its own
# app/src/command_*.cpp and registers itself (command_registry.hpp); those
# and main.cpp make the executable. The rest of app/src (the calibration job,
# the report, its charts) is the library pointcal::app, which tests link too.
get_property(libraries GLOBAL PROPERTY POINTCAL_LIBRARIES)
file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
set(command_sources ${app_sources})
list(FILTER command_sources INCLUDE REGEX ".*/(command_[^/]*|main)\\.cpp$")
list(FILTER app_sources EXCLUDE REGEX ".*/(command_[^/]*|main)\\.cpp$")

# The default scenario, compiled in (reconfigures when the file changes).
set(default_scenario ${PROJECT_SOURCE_DIR}/data/scenarios/irb120-dual-psd.yaml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${default_scenario})
file(READ ${default_scenario} POINTCAL_DEFAULT_SCENARIO)
configure_file(cmake/embedded_scenario.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/embedded_scenario.cpp @ONLY)
list(APPEND app_sources ${CMAKE_CURRENT_BINARY_DIR}/embedded_scenario.cpp)

add_library(pointcal_app STATIC ${app_sources})
target_include_directories(pointcal_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pointcal_app PUBLIC ${libraries} CLI11::CLI11)
target_compile_options(pointcal_app PRIVATE -Wall -Wextra -Wpedantic)
target_compile_definitions(pointcal_app PUBLIC POINTCAL_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
add_library(pointcal::app ALIAS pointcal_app)
set_property(GLOBAL APPEND PROPERTY POINTCAL_LIBRARIES pointcal::app)

add_executable(pointcal ${command_sources})
target_link_libraries(pointcal PRIVATE pointcal_app)
target_compile_options(pointcal PRIVATE -Wall -Wextra -Wpedantic)
# CLI11 is header-only in Debian (2.1.2) and most of each command file's
# compile: parsed once (POINTCAL_PCH).
if(POINTCAL_PCH)
  target_precompile_headers(pointcal PRIVATE <CLI/CLI.hpp> <Eigen/Core> <string> <vector>)
endif()
