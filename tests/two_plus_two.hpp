#pragma once
// Test support: the original system's protocol, 2 + 2 (two aligned poses on
// each of the lines of targets A = [PSD1, PSD2] and B = [PSD2, PSD1], four
// records, no fixture estimate), generated from a truth (aligned_poses.hpp).

#include <random>
#include <vector>

#include "aligned_poses.hpp"
#include "solver_problems.hpp"

namespace pointcal::test {

/// The default cell (offsets drawn in +-2 mrad by `seed`) with the laser
/// mount and the PSDs exactly as drawn and no tolerance declared: four
/// records cannot free them, so the truth must be the drawing.
inline TrueWorld exact_geometry_world(unsigned seed) {
  TrueWorld world = default_world(seed);
  world.laser.tolerance.reset();
  for (auto& psd : world.fixture.psds) psd.tolerance.reset();
  return world;
}

/// The V fixture with PSD2 turned 8 deg about the fixture x axis: B's line
/// then leaves the plane of A's, the two lines are skew.
inline kinematics::Fixture skew_dual_psd_fixture() {
  kinematics::Fixture f = dual_psd_fixture();
  kinematics::Psd& psd2 = f.psds[static_cast<std::size_t>(f.psd_index("PSD2"))];
  psd2.T_fixture_psd.linear() = Eigen::AngleAxisd(8.0 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                                psd2.T_fixture_psd.linear();
  return f;
}

/// The 2 + 2 cell: exact_geometry_world(seed) on the skew fixture, no
/// tolerances. (On the V fixture A and B are parallel, both along fixture
/// -z, and 2 + 2 is singular: docs/PROTOCOLS.md.)
inline TrueWorld two_plus_two_world(unsigned seed) {
  TrueWorld world = exact_geometry_world(seed);
  world.fixture = skew_dual_psd_fixture();
  for (auto& psd : world.fixture.psds) psd.tolerance.reset();
  return world;
}

/// Two poses per line of A and B: one near (100-140 mm before chain[0], roll
/// -1.4 to -0.6 rad), one far (200-250 mm, roll 0.6 to 1.4 rad), drawn by `seed`.
inline std::vector<PoseSpec> two_plus_two_specs(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> near(100, 140), far(200, 250), roll(0.6, 1.4);
  std::vector<PoseSpec> specs;
  for (const char* target : {"A", "B"}) {
    specs.push_back({target, near(rng), -roll(rng), std::nullopt});
    specs.push_back({target, far(rng), roll(rng), std::nullopt});
  }
  return specs;
}

/// The four records in `world` with `noise` (seeded).
inline std::vector<records::Record> two_plus_two_records(const TrueWorld& world, const GeneratorNoise& noise,
                                                       unsigned seed) {
  return aligned_records(world, two_plus_two_specs(seed), noise, seed + 1);
}

/// The problem the solver is told: the world's drawing (laser, fixture)
/// taken as exact, the four records, no fixture estimate.
inline solver::CalibrationProblem two_plus_two_problem(const TrueWorld& world, const GeneratorNoise& noise,
                                                       unsigned seed) {
  solver::CalibrationProblem p = nominal_problem(world, two_plus_two_records(world, noise, seed), noise);
  p.laser = world.laser;
  p.fixture = world.fixture;
  return p;
}

}  // namespace pointcal::test
