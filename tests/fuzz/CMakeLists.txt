# libFuzzer harnesses (configured with -DPOINTCAL_FUZZ=ON and clang; `make fuzz`).
# The pointcal libraries are then built with -fsanitize=fuzzer-no-link,address,undefined
# (top-level CMakeLists.txt); each harness links -fsanitize=fuzzer.
# Seeds: tests/fuzz/corpus/<harness>/ plus the samples and data/ (Makefile).
get_property(libraries GLOBAL PROPERTY POINTCAL_LIBRARIES)
set(fuzz_targets)
foreach(section robot camera fixture laser)
  add_executable(fuzz_${section} fuzz_sections.cpp)
  target_compile_definitions(fuzz_${section} PRIVATE POINTCAL_FUZZ_SECTION=${section})
  list(APPEND fuzz_targets fuzz_${section})
endforeach()
add_executable(fuzz_dataset fuzz_dataset.cpp)
add_executable(fuzz_detect fuzz_detect.cpp)
target_compile_definitions(fuzz_detect PRIVATE POINTCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
list(APPEND fuzz_targets fuzz_dataset fuzz_detect)
foreach(t ${fuzz_targets})
  target_link_libraries(${t} PRIVATE pointcal::datasets pointcal::vision)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()
add_custom_target(fuzz_harnesses DEPENDS ${fuzz_targets})
