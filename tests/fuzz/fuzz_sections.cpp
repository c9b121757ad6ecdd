// libFuzzer harness for the section files of CONTRACT.md §7 (`--robot`,
// `--camera`, `--fixture`, `--laser`): arbitrary bytes must either parse or
// raise the readers' one clean error, datasets::FileError. Anything else
// (another exception, a crash, a sanitizer report, a hang) is a finding.
// POINTCAL_FUZZ_SECTION (robot, camera, fixture, laser) picks the reader;
// each is built as its own binary (fuzz_robot, fuzz_camera, fuzz_fixture).

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "fuzz_input.hpp"

#ifndef POINTCAL_FUZZ_SECTION
#error "define POINTCAL_FUZZ_SECTION as robot, camera, fixture or laser"
#endif
#define POINTCAL_STR2(x) #x
#define POINTCAL_STR(x) POINTCAL_STR2(x)
#define POINTCAL_CAT2(a, b) a##b
#define POINTCAL_CAT(a, b) POINTCAL_CAT2(a, b)

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = pointcal::fuzz::write_input(data, size, POINTCAL_STR(POINTCAL_FUZZ_SECTION) ".yaml");
  try {
    (void)pointcal::datasets::POINTCAL_CAT(POINTCAL_CAT(load_, POINTCAL_FUZZ_SECTION), _file)(path);
  } catch (const pointcal::datasets::FileError&) {
    // the one clean error
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_%s: escaped exception (not a FileError): %s\n", POINTCAL_STR(POINTCAL_FUZZ_SECTION),
                 e.what());
    std::abort();
  }
  return 0;
}
