// The simulator's fault injection against what it injects: every dropout
// and spike it counts is a reading that is dark, or 0.5 mm off the noiseless
// truth, and none other is; refused moves leave the arm where it was, short
// ones stop on the segment at 20-80 %; a lost frame raises DeviceRefusal, an
// occluded tag is not detected, a second spot makes the pair ambiguous. The
// rates match the configured probabilities (binomial bounds). Per-pose
// streams give a pose the same draws whatever came before.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "pointcal/servo/faults.hpp"
#include "pointcal/sim/scenario.hpp"
#include "pointcal/vision/laser_spot.hpp"
#include "pointcal/vision/tag_detector.hpp"

namespace {

using namespace pointcal;

const char* kScenario = POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml";

// |observed - p n| within 5 binomial sigma.
void expect_rate(int observed, int trials, double p, const char* what) {
  const double sigma = std::sqrt(trials * p * (1 - p));
  EXPECT_NEAR(observed, p * trials, 5 * sigma + 1) << what << ": " << observed << " of " << trials;
}

// Joints at which PSD1 is lit: walk the view pose toward the fixture until the truth says so.
Eigen::VectorXd lit_joints(sim::World& world) {
  // Search a small grid around the view joints (the beam sweeps the plate).
  const Eigen::VectorXd q0 = world.readings();
  world.laser().set_on(true);
  for (double d4 = -0.4; d4 <= 0.4; d4 += 0.02)
    for (double d5 = -0.6; d5 <= 0.6; d5 += 0.02) {
      Eigen::VectorXd q = q0;
      q[3] += d4;
      q[4] += d5;
      world.arm().move_to(q);
      const auto ideal = world.ideal_psd_readings();
      for (const auto& [id, r] : ideal)
        if (r) return q;
    }
  return {};
}

TEST(SimFaults, EveryCountedPsdFaultIsADarkOrDisplacedReadingAndTheRatesMatch) {
  sim::Scenario s = sim::load_scenario(kScenario);
  s.world.faults.psd_dropout = 0.2;
  s.world.faults.psd_spike = 0.2;
  s.world.faults.psd_spike_mm = 0.5;
  auto world = sim::make_world(s);
  const Eigen::VectorXd q = lit_joints(*world);
  ASSERT_GT(q.size(), 0) << "no pose lights a PSD";
  const auto ideal = world->ideal_psd_readings();
  int lit_reads = 0, dark = 0, displaced = 0;
  for (int k = 0; k < 1000; ++k) {
    for (const auto& [id, r] : world->psds().read()) {
      if (!ideal.at(id)) {
        EXPECT_FALSE(r.has_value()) << "a fault never lights a dark PSD";
        continue;
      }
      ++lit_reads;
      if (!r) {
        ++dark;
        continue;
      }
      const double off = std::hypot(r->x_mm - ideal.at(id)->x_mm, r->y_mm - ideal.at(id)->y_mm);
      if (off > 0.1) {
        ++displaced;
        EXPECT_NEAR(off, 0.5, 0.02);
      }
    }
  }
  const auto& injected = world->injected_faults();
  EXPECT_EQ(dark, injected.count("psd_dropout") ? injected.at("psd_dropout") : 0);
  EXPECT_EQ(displaced, injected.count("psd_spike") ? injected.at("psd_spike") : 0);
  expect_rate(dark, lit_reads, 0.2, "dropouts");
  expect_rate(displaced, lit_reads - dark, 0.2, "spikes");
}

TEST(SimFaults, RefusedMovesStayAndShortMovesStopOnTheWay) {
  sim::Scenario s = sim::load_scenario(kScenario);
  s.world.faults.move_refused = 0.25;
  s.world.faults.move_short = 0.25;
  s.world.joint_resolution_rad = 0.0;  // readings exactly where the arm stopped
  auto world = sim::make_world(s);
  const Eigen::VectorXd a = world->readings();
  Eigen::VectorXd b = a;
  b[0] += 0.2;
  b[2] -= 0.1;
  int refused = 0, short_stops = 0, moves = 0;
  for (int k = 0; k < 400; ++k) {
    const Eigen::VectorXd start = world->readings();
    const Eigen::VectorXd target = k % 2 ? a : b;
    try {
      const Eigen::VectorXd settled = world->arm().move_to(target);
      ++moves;
      if ((settled - target).cwiseAbs().maxCoeff() > 1e-12) {
        ++short_stops;
        // On the segment: the same fraction on every joint that moves.
        const double f0 = (settled[0] - start[0]) / (target[0] - start[0]);
        const double f2 = (settled[2] - start[2]) / (target[2] - start[2]);
        EXPECT_NEAR(f0, f2, 1e-9);
        EXPECT_GE(f0, 0.2 - 1e-9);
        EXPECT_LE(f0, 0.8 + 1e-9);
      }
    } catch (const servo::DeviceRefusal&) {
      ++refused;
      EXPECT_EQ(world->readings(), start);
    }
  }
  EXPECT_EQ(refused, world->injected_faults().at("move_refused"));
  EXPECT_EQ(short_stops, world->injected_faults().at("move_short"));
  expect_rate(refused, 400, 0.25, "refusals");
  expect_rate(short_stops, moves, 0.25, "short stops");
}

TEST(SimFaults, LostFramesOccludedTagsAndSecondSpots) {
  sim::Scenario s = sim::load_scenario(kScenario);
  vision::TagDetector detector(s.fixture);
  {
    auto clean = sim::make_world(s);
    EXPECT_EQ(detector.detect(clean->camera().grab()).size(), s.fixture.tags.size());
  }
  {
    sim::Scenario lost = s;
    lost.world.faults.frame_lost = 1.0;
    auto world = sim::make_world(lost);
    EXPECT_THROW(world->camera().grab(), servo::DeviceRefusal);
  }
  {
    sim::Scenario occluded = s;
    occluded.world.faults.tag_occluded = 1.0;
    auto world = sim::make_world(occluded);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(detector.detect(world->camera().grab()).size(), s.fixture.tags.size() - 1);
  }
  {
    // A false tag: a second decode of a fixture id, somewhere else on the plate (both copies refused).
    sim::Scenario fake = s;
    fake.world.faults.false_tag = 1.0;
    auto world = sim::make_world(fake);
    int with_duplicate = 0;
    for (int k = 0; k < 5; ++k) {
      std::vector<vision::TagRejection> refused;
      const auto tags = detector.detect(world->camera().grab(), &refused);
      std::map<int, int> per_id;
      for (const auto& t : tags) ++per_id[t.id];
      for (const auto& r : refused) ++per_id[r.id];
      with_duplicate += std::any_of(per_id.begin(), per_id.end(), [](const auto& kv) { return kv.second > 1; });
    }
    EXPECT_GE(with_duplicate, 3) << "a false tag on the plate is detected in most frames";
  }
  {
    // A spot on the plate (laser on at a lit pose): found alone, ambiguous with a rival.
    auto clean = sim::make_world(s);
    const Eigen::VectorXd q = lit_joints(*clean);
    ASSERT_GT(q.size(), 0);
    clean->laser().set_on(true);
    const cv::Mat on = clean->camera().grab();
    clean->laser().set_on(false);
    const cv::Mat off = clean->camera().grab();
    ASSERT_TRUE(vision::find_laser_spot(on, off).has_value());
    sim::Scenario spots = s;
    spots.world.faults.second_spot = 1.0;
    auto world = sim::make_world(spots);
    world->arm().move_to(q);
    int ambiguous = 0;
    for (int k = 0; k < 5; ++k) {
      world->laser().set_on(true);
      const cv::Mat on2 = world->camera().grab();
      world->laser().set_on(false);
      ambiguous += !vision::find_laser_spot(on2, world->camera().grab()).has_value();
    }
    EXPECT_GE(ambiguous, 3) << "a second spot of 0.8-1.2 of the beam's power on a PSD housing is a rival";
    EXPECT_EQ(world->injected_faults().at("second_spot"), 5);  // laser-on frames only
  }
}

TEST(SimFaults, PerPoseStreamsGiveAPoseTheSameDrawsWhateverCameBefore) {
  sim::Scenario s = sim::load_scenario(kScenario);
  s.world.per_pose_streams = true;
  s.world.faults.psd_spike = 0.3;
  s.world.faults.move_short = 0.3;
  auto a = sim::make_world(s);
  auto b = sim::make_world(s);
  const Eigen::VectorXd q = lit_joints(*a);
  ASSERT_GT(q.size(), 0);
  // b has a different history before pose 4.
  b->laser().set_on(true);
  for (int k = 0; k < 7; ++k) {
    b->arm().move_to(q);
    (void)b->psds().read();
  }
  auto* la = dynamic_cast<servo::PoseListener*>(&a->arm());
  auto* lb = dynamic_cast<servo::PoseListener*>(&b->arm());
  ASSERT_TRUE(la && lb);
  la->pose_started(4);
  lb->pose_started(4);
  Eigen::VectorXd q2 = q;
  q2[4] += 0.001;
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(a->arm().move_to(k % 2 ? q : q2), b->arm().move_to(k % 2 ? q : q2));
    EXPECT_EQ(a->true_joint_variables(), b->true_joint_variables());
    const auto ra = a->psds().read(), rb = b->psds().read();
    for (const auto& [id, r] : ra) {
      ASSERT_EQ(r.has_value(), rb.at(id).has_value());
      if (r) EXPECT_EQ(r->x_mm, rb.at(id)->x_mm);
    }
  }
}

}  // namespace
