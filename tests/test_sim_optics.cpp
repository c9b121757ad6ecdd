// The simulator's light path against hand-worked geometry.
#include <gtest/gtest.h>

#include <cmath>

#include "pointcal/sim/optics.hpp"
#include "test_sim_common.hpp"

using namespace pointcal;
using sim::BeamHit;

namespace {
const Eigen::Vector4d kPlate(-100, 100, -70, 70);
kinematics::Ray<double> ray(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) {
  return {origin, direction.normalized()};
}
}  // namespace

TEST(SimOptics, NormalIncidenceOnAFlatPsd) {
  kinematics::Fixture f;
  kinematics::Psd p;
  p.id = "S";
  p.T_fixture_psd.translation() = Eigen::Vector3d(10, 5, 30);  // flat, facing +z
  p.reflectance = 0;
  f.psds.push_back(p);
  // Straight down through (12.5, 3.0): reading (2.5, -2.0), cos 1, nothing after.
  const auto hits = sim::trace_beam(ray({12.5, 3.0, 200}, {0, 0, -1}), f, kPlate);
  ASSERT_EQ(hits.size(), 1u);
  EXPECT_EQ(hits[0].surface, BeamHit::Surface::psd_active);
  EXPECT_NEAR(hits[0].x_mm, 2.5, 1e-12);
  EXPECT_NEAR(hits[0].y_mm, -2.0, 1e-12);
  EXPECT_NEAR(hits[0].cos_incidence, 1.0, 1e-12);
  EXPECT_NEAR((hits[0].point_fixture_mm - Eigen::Vector3d(12.5, 3.0, 30)).norm(), 0, 1e-12);
}

TEST(SimOptics, TargetAAt45DegreesReflectsAlongXOntoPsd2) {
  const auto f = test::dual_psd_fixture();
  // Down onto PSD1 at (-40, 0, 20) tilted 45°: the reflection runs along +x to PSD2 at (40, 0, 20).
  const auto hits = sim::trace_beam(ray({-40, 0, 200}, {0, 0, -1}), f, kPlate);
  ASSERT_EQ(hits.size(), 2u);  // PSD1, PSD2; PSD2 sends it straight up, out of the fixture
  EXPECT_EQ(hits[0].psd_index, 0);
  EXPECT_NEAR(hits[0].x_mm, 0, 1e-12);
  EXPECT_NEAR(hits[0].cos_incidence, std::sqrt(0.5), 1e-12);
  EXPECT_EQ(hits[1].psd_index, 1);
  EXPECT_NEAR((hits[1].point_fixture_mm - Eigen::Vector3d(40, 0, 20)).norm(), 0, 1e-9);
  EXPECT_NEAR(hits[1].power, 0.3, 1e-12);
  // PSD2 bounces it back up (+z), toward nothing: the trace ends there.
  // A beam 1 mm further along +x meets PSD1's plane (x + 40) + (z - 20) = 0 at
  // (-39, 0, 19): x = sqrt(2) along PSD1's x axis (cos45, 0, -sin45); it then runs
  // along +x at z = 19 to PSD2's plane -(x - 40) + (z - 20) = 0, at (39, 0, 19).
  const auto shifted = sim::trace_beam(ray({-39, 0, 200}, {0, 0, -1}), f, kPlate);
  ASSERT_GE(shifted.size(), 2u);
  EXPECT_NEAR(shifted[0].x_mm, std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(shifted[1].point_fixture_mm.z(), 19.0, 1e-9);
  EXPECT_NEAR(shifted[1].point_fixture_mm.x(), 39.0, 1e-9);
}

TEST(SimOptics, BeamMissingTheActiveAreaGivesNoReading) {
  const auto f = test::dual_psd_fixture();
  // 6 mm beside PSD1's window along y: it meets the housing (within 5 + 3 mm), which reflects nothing.
  auto hits = sim::trace_beam(ray({-40, 6.5, 200}, {0, 0, -1}), f, kPlate);
  ASSERT_EQ(hits.size(), 1u);
  EXPECT_EQ(hits[0].surface, BeamHit::Surface::psd_housing);
  // Far from any PSD it lands on the plate at z = 0.
  hits = sim::trace_beam(ray({0, 40, 200}, {0, 0, -1}), f, kPlate);
  ASSERT_EQ(hits.size(), 1u);
  EXPECT_EQ(hits[0].surface, BeamHit::Surface::plate);
  EXPECT_NEAR((hits[0].point_fixture_mm - Eigen::Vector3d(0, 40, 0)).norm(), 0, 1e-12);
  // Away from the fixture: no hit at all.
  EXPECT_TRUE(sim::trace_beam(ray({0, 0, 200}, {0, 0, 1}), f, kPlate).empty());
}
