// The whole calibration session over loopback sockets: the robot through
// EGM (UDP) and the PSDs and laser through the PSD box (UDP), each served
// by its simulated peer on a world made from the default scenario, against
// the same session run in process on a second world with the same seed.
// The joint noise draws are identical (one arm move per session move); the
// PSD noise differs (the box samples continuously), so a pose may align in
// one run and not the other. The two datasets agree within what the noise
// moves: the same plan and targets; for the poses aligned in both (at least
// half of the fewer), readings that differ by no more than two alignment
// tolerances plus the PSD noise; and in each run every record's joints put
// the true beam (the simulator's truth) where its PSDs read it, within the
// joint and PSD noise.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <mutex>

#include "drivers_peers.hpp"
#include "pointcal/drivers/egm_robot.hpp"
#include "pointcal/drivers/peers/egm_controller_peer.hpp"
#include "pointcal/drivers/peers/psd_box_server.hpp"
#include "pointcal/drivers/psd_box.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/servo/session.hpp"
#include "pointcal/sim/camera_renderer.hpp"
#include "pointcal/sim/optics.hpp"

namespace pointcal::drivers {
namespace {

struct MemorySink final : servo::RecordSink {
  std::vector<records::Record> records;
  void append(const records::Record& r) override { records.push_back(r); }
  void append_frame(const cv::Mat&, records::CameraFrame) override {}
  std::string save_record_image(const cv::Mat&, int id) override { return "r" + std::to_string(id) + ".png"; }
};

// The world's camera, locked against the peers' threads.
struct LockedCamera final : servo::Camera {
  servo::Camera& camera;
  std::mutex& mutex;
  LockedCamera(servo::Camera& c, std::mutex& m) : camera(c), mutex(m) {}
  cv::Mat grab() override {
    std::lock_guard lock(mutex);
    return camera.grab();
  }
  const vision::CameraModel& model() const override { return camera.model(); }
};

/// Where the true beam (the simulator's robot, offsets, laser mount and
/// fixture) crosses each PSD it lights at joint readings q, and the 1-sigma
/// of that crossing from the joints' repeatability (finite-difference
/// Jacobian of the crossing times the per-joint sigma).
struct BeamFromTruth {
  sim::WorldTruth truth;
  Eigen::Vector4d plate;
  double joint_sigma_rad;
  explicit BeamFromTruth(const sim::Scenario& s)
      : truth(sim::world_truth(s)),
        plate(sim::plate_bounds(truth.fixture, sim::RenderOptions{})),
        joint_sigma_rad(s.noise.joint_rad) {}

  std::map<std::string, Eigen::Vector2d> hits(const Eigen::VectorXd& q) const {
    const Eigen::Isometry3d T_fixture_flange =
        truth.T_base_fixture.inverse() * kinematics::flange_pose(truth.robot, q, truth.joint_offsets_rad);
    const kinematics::Ray<double> ray{T_fixture_flange * truth.laser.origin_flange_mm,
                                      T_fixture_flange.linear() * truth.laser.direction_flange};
    std::map<std::string, Eigen::Vector2d> out;
    for (const auto& hit : sim::trace_beam(ray, truth.fixture, plate))
      if (hit.surface == sim::BeamHit::Surface::psd_active)
        out[truth.fixture.psds[static_cast<std::size_t>(hit.psd_index)].id] = Eigen::Vector2d(hit.x_mm, hit.y_mm);
    return out;
  }

  std::map<std::string, std::pair<Eigen::Vector2d, double>> crossings(const Eigen::VectorXd& q) const {
    const auto at_q = hits(q);
    std::map<std::string, double> variance;
    for (Eigen::Index j = 0; j < q.size(); ++j) {
      const double h = 1e-6;
      Eigen::VectorXd qh = q;
      qh[j] += h;
      const auto moved = hits(qh);
      for (const auto& [id, xy] : at_q)
        if (moved.count(id)) variance[id] += ((moved.at(id) - xy) / h * joint_sigma_rad).squaredNorm();
    }
    std::map<std::string, std::pair<Eigen::Vector2d, double>> out;
    for (const auto& [id, xy] : at_q) out[id] = {xy, std::sqrt(variance[id])};
    return out;
  }
};

servo::SessionOptions small_session(const sim::Scenario& s) {
  servo::SessionOptions o;
  o.view_joints = s.session.view_joints;
  o.plan.poses_per_target = {{"A", 3}, {"B", 2}, {"P", 2}};
  o.plan.default_poses_per_target = 0;
  o.plan.distance_min_mm = s.session.distance_range_mm.x();
  o.plan.distance_max_mm = s.session.distance_range_mm.y();
  o.plan.roll_min_rad = s.session.roll_range_rad.x();
  o.plan.roll_max_rad = s.session.roll_range_rad.y();
  return o;
}

TEST(DriversSession, LoopbackSessionGivesTheInProcessDatasetWithinNoise) {
  const sim::Scenario scenario = test::default_scenario();
  const servo::CellModel model{scenario.robot, scenario.laser, scenario.camera, scenario.fixture};
  const servo::SessionOptions options = small_session(scenario);

  // In process.
  auto world_a = sim::make_world(scenario);
  MemorySink sink_a;
  const servo::SessionSummary a = servo::Session(model, options)
                                      .run(servo::Devices{world_a->arm(), world_a->psds(), world_a->camera(),
                                                          world_a->laser()},
                                           sink_a);

  // Over loopback.
  auto world_b = sim::make_world(scenario);
  std::mutex mutex;
  EgmRobotOptions ro;
  ro.local = {"127.0.0.1", 0};
  ro.max_speed_rad_s = 4.0;
  ro.settle_s = 0.02;
  EgmRobot robot(world_b->arm().joint_limits(), ro);
  peers::EgmControllerPeerOptions po;
  po.sensor = robot.local_endpoint();
  po.cycle_s = 0.002;
  po.speed_rad_s = 8.0;
  po.arm_mutex = &mutex;
  peers::EgmControllerPeer controller(world_b->arm(), po);
  peers::PsdBoxServerOptions bo;
  bo.rate_hz = 500;
  bo.device_mutex = &mutex;
  peers::PsdBoxServer box(world_b->psds(), &world_b->laser(), bo);
  PsdBoxOptions co;
  co.box = box.local_endpoint();
  co.local = {"127.0.0.1", 0};
  std::vector<std::string> ids;
  for (const auto& p : scenario.fixture.psds) ids.push_back(p.id);
  PsdBox psds(ids, co);
  PsdBoxLaser laser(psds);
  LockedCamera camera(world_b->camera(), mutex);
  MemorySink sink_b;
  const servo::SessionSummary b =
      servo::Session(model, options).run(servo::Devices{robot, psds, camera, laser}, sink_b);

  ASSERT_TRUE(a.fixture_found);
  ASSERT_TRUE(b.fixture_found);
  EXPECT_EQ(a.planned, b.planned);
  ASSERT_EQ(a.poses.size(), b.poses.size());
  // Pair the records of the poses aligned in both runs (a pose that fails in
  // one run may succeed in the other: the PSD noise is drawn differently).
  const auto record_of = [](const MemorySink& sink, int id) -> const records::Record& {
    for (const auto& r : sink.records) {
      if (r.id == id) return r;
    }
    throw std::logic_error("record " + std::to_string(id) + " not in the sink");
  };
  const double tolerance_mm = options.fine.tolerance_mm;
  const double psd_sigma_mm = scenario.noise.psd_mm;
  const BeamFromTruth truth(scenario);
  const auto expect_beam_where_read = [&](const records::Record& r, const char* run) {
    const auto predicted = truth.crossings(r.joints);
    for (const auto& [id, reading] : r.psd) {
      ASSERT_TRUE(predicted.count(id)) << run << " record " << r.id << ": the true beam misses " << id;
      const auto& [xy, sigma_joint_mm] = predicted.at(id);
      // 5 sigma of both noises: the reading's, and the joint readings' moved to the PSD.
      const double bound = 5.0 * std::hypot(psd_sigma_mm, sigma_joint_mm);
      EXPECT_LT((xy - Eigen::Vector2d(reading.x_mm, reading.y_mm)).norm(), bound)
          << run << " record " << r.id << " " << id << ": beam at (" << xy.transpose() << "), read ("
          << reading.x_mm << ", " << reading.y_mm << ")";
    }
  };
  for (const auto& r : sink_a.records) expect_beam_where_read(r, "in process");
  for (const auto& r : sink_b.records) expect_beam_where_read(r, "loopback");
  int matched = 0;
  for (std::size_t i = 0; i < a.poses.size(); ++i) {
    const auto& pa = a.poses[i];
    const auto& pb = b.poses[i];
    std::printf("pose %zu %s: in process %s (%d moves), loopback %s (%d moves)\n", i, pa.target.c_str(),
                servo::to_string(pa.result), pa.moves, servo::to_string(pb.result), pb.moves);
    EXPECT_EQ(pa.target, pb.target);
    if (!pa.record_id || !pb.record_id) continue;
    ++matched;
    const records::Record& ra = record_of(sink_a, *pa.record_id);
    const records::Record& rb = record_of(sink_b, *pb.record_id);
    EXPECT_EQ(ra.target, rb.target);
    ASSERT_EQ(ra.psd.size(), rb.psd.size()) << "pose " << i;
    for (const auto& [id, reading] : rb.psd) {
      ASSERT_TRUE(ra.psd.count(id)) << "pose " << i << ": " << id << " lit in one run only";
      const records::PsdReading& other = ra.psd.at(id);
      // Each run stopped within the tolerance of the centre on readings with
      // their own noise: they differ by at most two tolerances and 5 sigma of
      // the difference of two noisy readings.
      const double bound = 2 * tolerance_mm + 5 * std::sqrt(2.0) * psd_sigma_mm;
      EXPECT_LT(std::abs(reading.x_mm - other.x_mm), bound) << "pose " << i << " " << id;
      EXPECT_LT(std::abs(reading.y_mm - other.y_mm), bound) << "pose " << i << " " << id;
      // The same beam on the same PSD at nearly the same incidence.
      EXPECT_NEAR(reading.intensity, other.intensity, 0.05) << "pose " << i << " " << id;
    }
  }
  // Enough overlap to mean something: at least 2 poses, and half of the run
  // that aligned fewer.
  EXPECT_GE(matched, std::max(2, std::min(a.aligned, b.aligned) / 2));
  // One arm move per session move, give or take a final no-op hold.
  EXPECT_NEAR(controller.arm_moves(), b.moves, 2);
  std::printf("in process: %d/%d aligned, %d moves; loopback: %d/%d aligned, %d moves, %d arm moves\n", a.aligned,
              a.planned, a.moves, b.aligned, b.planned, b.moves, controller.arm_moves());
}

// A durable sink that cuts the robot's link once the first record is on disk.
struct CuttingSink final : servo::RecordSink {
  datasets::DatasetWriter writer;
  peers::EgmControllerPeer* controller = nullptr;
  explicit CuttingSink(datasets::DatasetWriter w) : writer(std::move(w)) {}
  void append(const records::Record& r) override {
    writer.append(r);
    controller->set_silent(true);
  }
  void append_frame(const cv::Mat&, records::CameraFrame) override {}
  std::string save_record_image(const cv::Mat&, int) override { return ""; }
};

TEST(DriversSession, LostLinkStopsTheSessionAndKeepsWhatWasRecorded) {
  const sim::Scenario scenario = test::default_scenario();
  const servo::CellModel model{scenario.robot, scenario.laser, scenario.camera, scenario.fixture};
  servo::SessionOptions options = small_session(scenario);
  options.plan.poses_per_target = {{"P", 3}};
  auto world = sim::make_world(scenario);
  std::mutex mutex;
  EgmRobotOptions ro;
  ro.local = {"127.0.0.1", 0};
  ro.max_speed_rad_s = 4.0;
  ro.settle_s = 0.02;
  ro.receive_timeout_s = 0.3;
  EgmRobot robot(world->arm().joint_limits(), ro);
  peers::EgmControllerPeerOptions po;
  po.sensor = robot.local_endpoint();
  po.cycle_s = 0.002;
  po.speed_rad_s = 8.0;
  po.arm_mutex = &mutex;
  peers::EgmControllerPeer controller(world->arm(), po);
  peers::PsdBoxServerOptions bo;
  bo.rate_hz = 500;
  bo.device_mutex = &mutex;
  peers::PsdBoxServer box(world->psds(), &world->laser(), bo);
  PsdBoxOptions co;
  co.box = box.local_endpoint();
  co.local = {"127.0.0.1", 0};
  PsdBox psds({"PSD1", "PSD2"}, co);
  PsdBoxLaser laser(psds);
  LockedCamera camera(world->camera(), mutex);

  const auto dir = std::filesystem::temp_directory_path() / "pointcal_test_drivers_session_cut";
  std::filesystem::remove_all(dir);
  datasets::Dataset header;
  header.robot = scenario.robot;
  header.laser = scenario.laser;
  header.camera = scenario.camera;
  header.fixture = scenario.fixture;
  CuttingSink sink(datasets::DatasetWriter::create(dir, header));
  sink.controller = &controller;
  try {
    servo::Session(model, options).run(servo::Devices{robot, psds, camera, laser}, sink);
    FAIL() << "the session went on without the robot";
  } catch (const DriverError& e) {
    EXPECT_EQ(e.kind(), DriverErrorKind::timeout) << e.what();
    EXPECT_NE(std::string(e.what()).find("EGM robot"), std::string::npos) << e.what();
  }
  // The record made before the cut is on disk and reads back.
  const datasets::Dataset kept = datasets::read_dataset(dir);
  ASSERT_EQ(kept.records.size(), 1u);
  EXPECT_EQ(kept.records[0].target, "P");
  // And the arm was not moved after the link went quiet.
  const int moves_at_cut = controller.arm_moves();
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(controller.arm_moves(), moves_at_cut);
}

}  // namespace
}  // namespace pointcal::drivers
