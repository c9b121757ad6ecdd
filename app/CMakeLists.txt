# The `pointcal` command line. Each subcommand lives in its own
# app/src/command_*.cpp and registers itself (command_registry.hpp); the
# report and other app-level code are in app/src too.
get_property(libraries GLOBAL PROPERTY POINTCAL_LIBRARIES)
file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER app_sources EXCLUDE REGEX ".*/main\\.cpp$")
add_library(pointcal_app OBJECT ${app_sources})
target_include_directories(pointcal_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pointcal_app PUBLIC ${libraries} CLI11::CLI11)
target_compile_options(pointcal_app PRIVATE -Wall -Wextra -Wpedantic)
target_compile_definitions(pointcal_app PUBLIC POINTCAL_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
add_executable(pointcal src/main.cpp)
target_link_libraries(pointcal PRIVATE pointcal_app)
