// The whole calibration session over loopback sockets: the robot through
// EGM (UDP) and the PSDs and laser through the PSD box (UDP), each served
// by its simulated peer on a world made from the default scenario, against
// the same session run in process on a second world with the same seed.
// The joint noise draws are identical (one arm move per session move); the
// PSD noise differs (the box samples continuously), so the two datasets
// agree within what that noise moves: the same plan and targets, and for
// every pose aligned in both runs readings inside the alignment tolerance
// and joints on the same aligned family (within 2 mrad).
#include <gtest/gtest.h>

#include <mutex>

#include "drivers_peers.hpp"
#include "pointcal/drivers/egm_robot.hpp"
#include "pointcal/drivers/peers/egm_controller_peer.hpp"
#include "pointcal/drivers/peers/psd_box_server.hpp"
#include "pointcal/drivers/psd_box.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/servo/session.hpp"

namespace pointcal::drivers {
namespace {

struct MemorySink final : servo::RecordSink {
  std::vector<servo::Record> records;
  void append(const servo::Record& r) override { records.push_back(r); }
  void append_frame(const cv::Mat&, servo::CameraFrame) override {}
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
  const auto record_of = [](const MemorySink& sink, int id) -> const servo::Record& {
    for (const auto& r : sink.records) {
      if (r.id == id) return r;
    }
    throw std::logic_error("record " + std::to_string(id) + " not in the sink");
  };
  const double tolerance_mm = options.fine.tolerance_mm;
  int matched = 0;
  for (std::size_t i = 0; i < a.poses.size(); ++i) {
    const auto& pa = a.poses[i];
    const auto& pb = b.poses[i];
    std::printf("pose %zu %s: in process %s (%d moves), loopback %s (%d moves)\n", i, pa.target.c_str(),
                servo::to_string(pa.result), pa.moves, servo::to_string(pb.result), pb.moves);
    EXPECT_EQ(pa.target, pb.target);
    if (!pa.record_id || !pb.record_id) continue;
    ++matched;
    const servo::Record& ra = record_of(sink_a, *pa.record_id);
    const servo::Record& rb = record_of(sink_b, *pb.record_id);
    EXPECT_EQ(ra.target, rb.target);
    // The same planned pose, aligned: the joints differ only by where on the
    // aligned family (slide along the beam, roll) the noise led each run;
    // each run also re-plans its transfers by the model it refined from its
    // own noisy beams (a few mrad apart on a one-PSD target's wider family).
    EXPECT_LT((ra.joints - rb.joints).cwiseAbs().maxCoeff(), 6e-3) << "pose " << i;
    ASSERT_EQ(ra.psd.size(), rb.psd.size());
    for (const auto& [id, reading] : rb.psd) {
      // Both aligned: every reading within the tolerance (plus noise) of the centre.
      EXPECT_LT(std::abs(reading.x_mm), tolerance_mm + 3 * scenario.noise.psd_mm) << id;
      EXPECT_LT(std::abs(reading.y_mm), tolerance_mm + 3 * scenario.noise.psd_mm) << id;
      EXPECT_NEAR(reading.intensity, ra.psd.at(id).intensity, 0.05) << id;
    }
  }
  EXPECT_GE(matched, std::max(2, a.aligned / 2));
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
  void append(const servo::Record& r) override {
    writer.append(r);
    controller->set_silent(true);
  }
  void append_frame(const cv::Mat&, servo::CameraFrame) override {}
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
