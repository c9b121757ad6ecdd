// What `pointcal simulate` hands the session: the scenario's session keys
// (CONTRACT.md section 8, data/scenarios/README.md) reach servo::SessionOptions,
// and absent keys leave servo's own defaults.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>

#include "pointcal/app/session_options.hpp"
#include "pointcal/app/simulation_job.hpp"
#include "pointcal/drivers/cell_file.hpp"
#include "pointcal/datasets/yaml_node.hpp"
#include "pointcal/servo/fine_alignment.hpp"
#include "pointcal/sim/scenario.hpp"

namespace {

using namespace pointcal;

const std::string kScenario = POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml";

std::string text_of(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The default scenario with `line` inserted at the top of its session section.
sim::Scenario with_session_line(const std::string& line) {
  std::string text = text_of(kScenario);
  const auto at = text.find("\nsession:\n");
  EXPECT_NE(at, std::string::npos);
  text.insert(at + 10, "  " + line + "\n");
  return sim::read_scenario(datasets::YamlNode::from_string(text, "edited scenario"));
}

TEST(SessionOptions, ScenarioSessionKeysReachTheSession) {
  const sim::Scenario s = sim::load_scenario(kScenario);
  const servo::SessionOptions o = app::session_options_from_scenario(s);
  int planned = 0;
  for (const auto& [target, count] : s.session.poses_per_target) {
    ASSERT_TRUE(o.plan.poses_per_target.count(target)) << target;
    EXPECT_EQ(o.plan.poses_per_target.at(target), count) << target;
    planned += count;
  }
  EXPECT_GT(planned, 0);
  EXPECT_EQ(o.plan.distance_min_mm, s.session.distance_range_mm.x());
  EXPECT_EQ(o.plan.distance_max_mm, s.session.distance_range_mm.y());
  ASSERT_TRUE(s.session.cone_range_rad.has_value());
  EXPECT_EQ(o.plan.cone_min_rad, s.session.cone_range_rad->x());
  EXPECT_EQ(o.plan.cone_max_rad, s.session.cone_range_rad->y());
  ASSERT_TRUE(o.noise.has_value());
  EXPECT_EQ(o.noise->joint_rad, s.noise.joint_rad);
  EXPECT_EQ(o.noise->psd_mm, s.noise.psd_mm);
  EXPECT_TRUE(static_cast<bool>(o.planner));  // the default planner is the observability planner
}

TEST(SessionOptions, FineToleranceFromTheScenarioOrServosDefault) {
  const sim::Scenario absent = sim::load_scenario(kScenario);
  ASSERT_FALSE(absent.session.fine_tolerance_mm.has_value());
  EXPECT_EQ(app::session_options_from_scenario(absent).fine.tolerance_mm, servo::FineAlignmentOptions{}.tolerance_mm);

  const sim::Scenario given = with_session_line("fine_tolerance_mm: 0.02");
  ASSERT_TRUE(given.session.fine_tolerance_mm.has_value());
  EXPECT_EQ(*given.session.fine_tolerance_mm, 0.02);
  EXPECT_EQ(app::session_options_from_scenario(given).fine.tolerance_mm, 0.02);

  for (const std::string bad : {"0", "-0.01", ".nan", ".inf", "wide"}) {
    try {
      (void)with_session_line("fine_tolerance_mm: " + bad);
      ADD_FAILURE() << "fine_tolerance_mm " << bad << " accepted";
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find("session.fine_tolerance_mm"), std::string::npos) << e.what();
    }
  }
}

// The shipped IRB 120 cell asks for the default scenario's protocol: `pointcal
// run` must then plan exactly as `pointcal simulate` does.
TEST(SessionOptions, TheCellFilePlansAsTheScenarioWithTheSameSessionKeys) {
  const sim::Scenario s = sim::load_scenario(kScenario);
  const drivers::CellConfig cell = drivers::load_cell_file(POINTCAL_SOURCE_DIR "/data/cells/irb120-egm.yaml");
  const servo::SessionOptions a = app::session_options_from_scenario(s);
  const servo::SessionOptions b = app::session_options_from_plan(cell.session, cell.noise);
  EXPECT_EQ(a.plan.poses_per_target, b.plan.poses_per_target);
  EXPECT_EQ(a.plan.distance_min_mm, b.plan.distance_min_mm);
  EXPECT_EQ(a.plan.distance_max_mm, b.plan.distance_max_mm);
  EXPECT_EQ(a.plan.cone_min_rad, b.plan.cone_min_rad);
  EXPECT_EQ(a.plan.cone_max_rad, b.plan.cone_max_rad);
  EXPECT_EQ(a.plan.roll_min_rad, b.plan.roll_min_rad);
  EXPECT_EQ(a.fine.tolerance_mm, b.fine.tolerance_mm);
  EXPECT_EQ(a.psd_agreement_mm, b.psd_agreement_mm);
  EXPECT_TRUE(static_cast<bool>(b.planner));  // observability, as simulate
  ASSERT_EQ(a.view_joints.size(), b.view_joints.size());
  EXPECT_TRUE(a.view_joints[0].isApprox(b.view_joints[0]));
  // and a planner that is not the default is honoured
  drivers::CellConfig spread = cell;
  spread.session.planner = "spread";
  EXPECT_FALSE(static_cast<bool>(app::session_options_from_plan(spread.session, spread.noise).planner));
}

}  // namespace
