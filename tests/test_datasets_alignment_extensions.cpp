// The optional extensions of a record's alignment block (alignment.pose, the
// planned pose index; alignment.faults, [{kind, message}]): written, read
// back equal (messages with YAML's special characters included), absent in
// a record without them, and bad values named by key path.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/file_error.hpp"

namespace {

using namespace pointcal;
namespace fs = std::filesystem;

fs::path sample() { return POINTCAL_SOURCE_DIR "/datasets/samples/irb120-dual-psd"; }

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("pointcal-align-ext-" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(AlignmentExtensions, PoseAndFaultsRoundTrip) {
  datasets::Dataset d = datasets::read_dataset(sample());
  ASSERT_GE(d.records.size(), 2u);
  ASSERT_TRUE(d.records[0].alignment.has_value());
  d.records[0].alignment->pose_index = 7;
  d.records[0].alignment->faults = {{"psd_spike", "PSD1 read (0.5, -0.1) mm once: \"odd\" # not a comment"},
                                    {"move_refused", "the arm refused the move: - [x]"}};
  const fs::path dir = scratch("roundtrip");
  datasets::write_dataset(dir, d);
  const datasets::Dataset back = datasets::read_dataset(dir);
  ASSERT_TRUE(back.records[0].alignment.has_value());
  EXPECT_EQ(back.records[0].alignment->pose_index, 7);
  ASSERT_EQ(back.records[0].alignment->faults.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(back.records[0].alignment->faults[k].kind, d.records[0].alignment->faults[k].kind);
    EXPECT_EQ(back.records[0].alignment->faults[k].message, d.records[0].alignment->faults[k].message);
  }
  // The second record had neither key: still none.
  if (back.records[1].alignment) {
    EXPECT_FALSE(back.records[1].alignment->pose_index.has_value());
    EXPECT_TRUE(back.records[1].alignment->faults.empty());
  }
  std::ifstream in(dir / "dataset.yaml");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text.find("faults:"), text.rfind("faults:")) << "only the record with faults writes the key";
}

TEST(AlignmentExtensions, BadValuesAreNamedByKeyPath) {
  datasets::Dataset d = datasets::read_dataset(sample());
  d.records[0].alignment->pose_index = -1;
  try {
    datasets::write_dataset(scratch("negative"), d);
    ADD_FAILURE() << "a negative pose index was written";
  } catch (const datasets::FileError& e) {
    EXPECT_EQ(e.key_path(), "records[0] (id " + std::to_string(d.records[0].id) + ").alignment.pose");
  }
  d.records[0].alignment->pose_index = 0;
  d.records[0].alignment->faults = {{"", "no kind"}};
  try {
    datasets::write_dataset(scratch("nokind"), d);
    ADD_FAILURE() << "a fault without a kind was written";
  } catch (const datasets::FileError& e) {
    EXPECT_EQ(e.key_path(), "records[0] (id " + std::to_string(d.records[0].id) + ").alignment.faults[0].kind");
  }
}

}  // namespace
