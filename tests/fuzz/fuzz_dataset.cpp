// libFuzzer harness for dataset.yaml (CONTRACT.md §5) through read_dataset,
// the reader `pointcal calibrate` uses: arbitrary bytes must either give a
// valid dataset or one datasets::FileError. Anything else is a finding.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pointcal::fuzz::write_input(data, size, "dataset.yaml");
  try {
    const pointcal::datasets::Dataset dataset = pointcal::datasets::read_dataset(pointcal::fuzz::scratch_dir());
    // What was read must write back (validate + emit) without complaint.
    (void)pointcal::datasets::dataset_to_yaml(dataset);
  } catch (const pointcal::datasets::FileError&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_dataset: escaped exception (not a FileError): %s\n", e.what());
    std::abort();
  }
  return 0;
}
