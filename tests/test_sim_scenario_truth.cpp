// CONTRACT.md §8: the world is what the scenario says. Where truth omits the
// laser, the hand-eye or a PSD, the real one is exactly the nominal one, and
// the simulator adds no manufacturing error the scenario does not ask for.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "pointcal/datasets/yaml_node.hpp"
#include "pointcal/sim/scenario.hpp"

using namespace pointcal;

namespace {

std::string shipped_scenario_text() {
  std::ifstream in(POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The shipped scenario without its sim: line and without the truth's laser and hand-eye.
std::string bare_scenario_text() {
  std::istringstream in(shipped_scenario_text());
  std::string line, out;
  bool in_truth = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != ' ' && line[0] != '#') in_truth = line.rfind("truth:", 0) == 0;
    if (line.rfind("sim:", 0) == 0) continue;
    if (in_truth && (line.rfind("  laser:", 0) == 0 || line.rfind("  T_flange_camera:", 0) == 0)) continue;
    out += line + "\n";
  }
  return out;
}

double distance(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}

}  // namespace

TEST(SimScenarioTruth, AScenarioThatAsksForNoErrorSimulatesTheNominalCell) {
  const sim::Scenario s = sim::read_scenario(datasets::YamlNode::from_string(bare_scenario_text(), "bare.yaml"));
  const sim::WorldTruth t = sim::world_truth(s);
  ASSERT_EQ(t.fixture.psds.size(), s.fixture.psds.size());
  for (std::size_t k = 0; k < t.fixture.psds.size(); ++k)
    EXPECT_EQ(distance(t.fixture.psds[k].T_fixture_psd, s.fixture.psds[k].T_fixture_psd), 0.0) << s.fixture.psds[k].id;
  EXPECT_EQ((t.laser.origin_flange_mm - s.laser.origin_flange_mm).norm(), 0.0);
  EXPECT_EQ((t.laser.direction_flange - s.laser.direction_flange).norm(), 0.0);
  EXPECT_EQ(distance(t.camera.T_flange_camera, s.camera.T_flange_camera), 0.0);
}

TEST(SimScenarioTruth, TheShippedScenarioAsksForItsPsdErrorsAndGetsThemWithinTheirBounds) {
  const sim::Scenario s = sim::read_scenario(datasets::YamlNode::from_string(shipped_scenario_text(), "irb120.yaml"));
  EXPECT_DOUBLE_EQ(s.psd_centre_error_mm, 0.1);
  const sim::WorldTruth t = sim::world_truth(s);
  for (std::size_t k = 0; k < t.fixture.psds.size(); ++k) {
    const Eigen::Isometry3d D = s.fixture.psds[k].T_fixture_psd.inverse() * t.fixture.psds[k].T_fixture_psd;
    EXPECT_GT(D.translation().norm(), 0.0) << "no error drawn for " << s.fixture.psds[k].id;
    EXPECT_LE(D.translation().norm(), 0.1 + 1e-12);
    EXPECT_NEAR(D.translation().z(), 0.0, 1e-12);  // in the PSD's plane
    EXPECT_LE(Eigen::AngleAxisd(D.linear()).angle(), s.psd_tilt_error_rad + 1e-12);
  }
}
