# pointcal_library(NAME DEPS dep...) builds NAME/src/*.cpp into pointcal::NAME
# with NAME/include as its public include directory.
function(pointcal_library name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
  if(sources)
    add_library(pointcal_${name} STATIC ${sources})
    target_include_directories(pointcal_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                                PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(pointcal_${name} PUBLIC ${ARG_DEPS})
    target_compile_options(pointcal_${name} PRIVATE -Wall -Wextra -Wpedantic)
  else()
    add_library(pointcal_${name} INTERFACE)
    target_include_directories(pointcal_${name} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(pointcal_${name} INTERFACE ${ARG_DEPS})
  endif()
  add_library(pointcal::${name} ALIAS pointcal_${name})
  set_property(GLOBAL APPEND PROPERTY POINTCAL_LIBRARIES pointcal::${name})
endfunction()
