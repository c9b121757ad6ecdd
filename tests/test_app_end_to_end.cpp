// End to end through the command line, judged by the simulator's truth:
// `pointcal demo` and `pointcal simulate` + `pointcal calibrate`.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "pointcal/sim/scenario.hpp"

namespace fs = std::filesystem;
using namespace pointcal;

namespace {

const std::string kBinary = POINTCAL_BINARY_DIR "/app/pointcal";

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("pointcal-e2e-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

int run(const std::string& args, const fs::path& log) {
  return std::system((kBinary + " " + args + " > " + log.string() + " 2>&1").c_str());
}

std::string text_of(const fs::path& path) {
  std::stringstream s;
  s << std::ifstream(path).rdbuf();
  return s.str();
}

// Every identifiable offset within 4 sigma of the truth (a few percent of
// honest runs would fail 3 sigma on one of five joints), joint 1 reported unidentifiable.
void expect_offsets_match_truth(const datasets::ResultFile& result, const datasets::GroundTruth& truth) {
  ASSERT_EQ(result.joint_offsets_rad.size(), truth.joint_offsets_rad.size());
  EXPECT_FALSE(result.identifiable[0]) << "the fixture pose absorbs joint 1";
  EXPECT_FALSE(result.joint_offsets_sigma_rad[0].has_value());
  int identified = 0;
  for (Eigen::Index i = 0; i < result.joint_offsets_rad.size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (!result.identifiable[k]) continue;
    ++identified;
    ASSERT_TRUE(result.joint_offsets_sigma_rad[k].has_value());
    const double sigma = *result.joint_offsets_sigma_rad[k];
    EXPECT_GT(sigma, 0.0);
    EXPECT_LT(std::abs(result.joint_offsets_rad[i] - truth.joint_offsets_rad[i]), 4.0 * sigma)
        << "joint " << i + 1 << ": " << result.joint_offsets_rad[i] << " vs truth " << truth.joint_offsets_rad[i]
        << ", sigma " << sigma;
  }
  EXPECT_GE(identified, 4);
}

}  // namespace

TEST(EndToEnd, DemoCalibratesTheEmbeddedScenarioWithinItsSigma) {
  const fs::path out = scratch("demo");
  const int status = run("demo --out " + out.string(), out.string() + ".log");
  ASSERT_EQ(status, 0) << text_of(out.string() + ".log");
  const auto dataset = datasets::read_dataset(out / "dataset");
  ASSERT_TRUE(dataset.ground_truth.has_value());
  // Every planned pose of the embedded scenario (the source tree's default) aligns.
  std::size_t planned = 0;
  for (const auto& [target, count] :
       sim::load_scenario(POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml").session.poses_per_target)
    planned += static_cast<std::size_t>(count);
  EXPECT_EQ(dataset.records.size(), planned);
  const std::string n = std::to_string(planned);
  EXPECT_NE(text_of(out.string() + ".log").find(n + " of " + n + " poses aligned"), std::string::npos);
  const auto result = datasets::read_result_file(out / "result.yaml");
  expect_offsets_match_truth(result, *dataset.ground_truth);
  EXPECT_TRUE(fs::exists(out / "report.html"));
  EXPECT_TRUE(fs::exists(out / "report.md"));
  EXPECT_NE(text_of(out.string() + ".log").find("not identifiable"), std::string::npos);
  fs::remove_all(out);
  fs::remove(out.string() + ".log");
}

TEST(EndToEnd, CalibrateRefusesADatasetThatIsNotThere) {
  const fs::path out = scratch("missing");
  const int status = run("calibrate " + out.string() + " --out " + out.string(), out.string() + ".log");
  EXPECT_NE(status, 0);
  const std::string log = text_of(out.string() + ".log");
  EXPECT_NE(log.find(out.string()), std::string::npos) << log;
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;
  EXPECT_FALSE(fs::exists(out / "result.yaml"));
  fs::remove(out.string() + ".log");
}
