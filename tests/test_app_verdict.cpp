// `pointcal calibrate` on datasets whose cell is not as the file says, made
// from the shipped sample (a simulated session with its ground truth): a
// rejected calibration exits 3, writes status: rejected with the reason and
// the diagnosis, and the report and the summary open with REJECTED; a single
// bad record is set aside, named in outliers:, and the result accepted.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "command_runner.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/result_file.hpp"

using namespace pointcal;
namespace fs = std::filesystem;

namespace {

const fs::path kSample = POINTCAL_SOURCE_DIR "/datasets/samples/irb120-dual-psd";

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("pointcal-verdict-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST(AppVerdict, ASampleWithAPsdOffItsDrawingIsRejectedWithExitStatus3) {
  datasets::Dataset d = datasets::read_dataset(kSample);
  // The file now says PSD1 sits 0.5 mm away from where the session found it, exactly.
  d.fixture.psds[0].T_fixture_psd.translation() += Eigen::Vector3d(0.5, -0.2, 0.0);
  d.fixture.psds[0].tolerance.reset();
  const fs::path dir = scratch("psd"), out = dir / "out";
  datasets::write_dataset(dir / "data", d);
  const auto run = test::run_pointcal({"calibrate", (dir / "data").string(), "--out", out.string(), "--folds", "0"});
  EXPECT_EQ(run.status, 3) << run.out << run.err;
  EXPECT_EQ(run.error_lines(), 1) << run.err;
  EXPECT_EQ(run.out.rfind("REJECTED", 0), 0u) << run.out;
  const datasets::ResultFile result = datasets::read_result_file(out / "result.yaml");
  EXPECT_EQ(result.status, "rejected");
  ASSERT_TRUE(result.rejection.has_value());
  const std::string yaml = read_text(out / "result.yaml");
  EXPECT_NE(yaml.find("PSD1 is not as drawn"), std::string::npos) << yaml;
  const std::string html = read_text(out / "report.html");
  const auto verdict = html.find("REJECTED"), offsets = html.find("<h2>Offsets</h2>");
  ASSERT_NE(verdict, std::string::npos);
  EXPECT_LT(verdict, offsets);
  fs::remove_all(dir);
}

TEST(AppVerdict, ASampleWithOneGlitchedRecordIsAcceptedWithTheRecordSetAside) {
  datasets::Dataset d = datasets::read_dataset(kSample);
  ASSERT_GE(d.records.size(), 10u);  // 10 % of 10: one record may be set aside
  const int bad = d.records[5].id;
  d.records[5].joints[2] += 4e-3;
  const fs::path dir = scratch("glitch"), out = dir / "out";
  datasets::write_dataset(dir / "data", d);
  const auto run = test::run_pointcal({"calibrate", (dir / "data").string(), "--out", out.string(), "--folds", "0"});
  ASSERT_EQ(run.status, 0) << run.out << run.err;
  EXPECT_EQ(run.out.rfind("ACCEPTED", 0), 0u) << run.out;
  const datasets::ResultFile result = datasets::read_result_file(out / "result.yaml");
  EXPECT_EQ(result.status, "accepted");
  EXPECT_FALSE(result.rejection.has_value());
  ASSERT_EQ(result.outliers.size(), 1u);
  EXPECT_EQ(result.outliers[0].id, bad);
  EXPECT_EQ(result.records_used, static_cast<int>(d.records.size()) - 1);
  // Still within 4 sigma of the simulator's truth on every identified joint.
  ASSERT_TRUE(d.ground_truth.has_value());
  for (std::size_t i = 0; i < result.identifiable.size(); ++i) {
    if (!result.identifiable[i]) continue;
    const double error = result.joint_offsets_rad[static_cast<Eigen::Index>(i)] -
                         d.ground_truth->joint_offsets_rad[static_cast<Eigen::Index>(i)];
    EXPECT_LT(std::abs(error), 4 * *result.joint_offsets_sigma_rad[i]) << "joint " << i + 1;
  }
  fs::remove_all(dir);
}

TEST(AppVerdict, TheUnchangedSampleIsAcceptedWithNothingSetAside) {
  const fs::path dir = scratch("clean");
  const auto run = test::run_pointcal({"calibrate", kSample.string(), "--out", dir.string(), "--folds", "0"});
  ASSERT_EQ(run.status, 0) << run.out << run.err;
  const datasets::ResultFile result = datasets::read_result_file(dir / "result.yaml");
  EXPECT_EQ(result.status, "accepted");
  EXPECT_TRUE(result.outliers.empty());
  fs::remove_all(dir);
}
