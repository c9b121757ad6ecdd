#pragma once
/// The simulated cell behind servo's device interfaces (servo/devices.hpp):
/// the true robot (nominal table plus true zero offsets, repeatability,
/// encoder resolution, motion time), the true laser mount and hand-eye, the
/// true fixture (drawing plus manufacturing errors) at its true pose, PSD
/// optics and noise, and rendered camera frames.
///
/// Joint model: a move settles with the readings at the target (to the
/// encoder resolution); each joint's true position scatters about the
/// reading by the repeatability, drawn afresh per move. The DH variable is
/// theta_i = (q_i + e_i) + theta_offset_i + delta_i (CONTRACT.md §1).
/// Same seed and same calls -> same readings and images.

#include <cstdint>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/kinematics/laser_beam.hpp"
#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/servo/devices.hpp"
#include "pointcal/servo/faults.hpp"
#include "pointcal/sim/camera_renderer.hpp"
#include "pointcal/sim/optics.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::sim {

/// What the cell really is (never shown to the pipeline).
struct WorldTruth {
  kinematics::RobotModel robot;        ///< the arm's geometry and limits (the nominal table)
  Eigen::VectorXd joint_offsets_rad;   ///< delta, one per joint
  kinematics::LaserBeam laser;         ///< the real mount, flange frame
  vision::CameraModel camera;          ///< real intrinsics and T_flange_camera
  kinematics::Fixture fixture;         ///< the real PSD frames and tags, fixture frame
  Eigen::Isometry3d T_base_fixture = Eigen::Isometry3d::Identity();
};

/// Faults the simulated hardware injects (scenario key `faults:`,
/// data/scenarios/README.md). Probabilities in [0, 1], each drawn
/// independently from the world's fault stream; all zero (the default):
/// no fault and no draw, the world behaves exactly as without them.
struct FaultRates {
  double psd_dropout = 0.0;   ///< per read and lit PSD: reads dark
  double psd_spike = 0.0;     ///< per read and lit PSD: x, y jump by psd_spike_mm in a random direction
  double psd_spike_mm = 0.5;
  double tag_occluded = 0.0;  ///< per frame: a disc covers one tag the camera sees
  double false_tag = 0.0;     ///< per frame: a copy of a fixture tag lies elsewhere on the plate
  double second_spot = 0.0;   ///< per frame with the laser on: a second bright spot on the plate
  double frame_lost = 0.0;    ///< per grab: no frame (servo::DeviceRefusal)
  double move_refused = 0.0;  ///< per move: the controller refuses, the arm stays (servo::DeviceRefusal)
  double move_short = 0.0;    ///< per move: the arm stops at 20-80 % of the way
  bool any() const {
    return psd_dropout > 0 || psd_spike > 0 || tag_occluded > 0 || false_tag > 0 || second_spot > 0 ||
           frame_lost > 0 || move_refused > 0 || move_short > 0;
  }
};

/// The hardware's behaviour; defaults are those of data/scenarios/README.md.
struct WorldOptions {
  double joint_repeatability_rad = 1.0e-5;  ///< 1-sigma of a joint's true position about its reading
  double joint_resolution_rad = 1.0e-6;     ///< encoder quantum of the readings; 0 = continuous
  double joint_speed_rad_s = 1.0;           ///< every joint; a move lasts max_i |dq_i| / speed
  double settle_s = 0.3;                    ///< added to every move
  double psd_noise_mm = 0.002;              ///< 1-sigma of x and y
  double psd_resolution_mm = 0.001;         ///< quantum of x and y; 0 = continuous
  double psd_intensity_noise = 0.01;        ///< relative 1-sigma of the intensity
  OpticsOptions optics;
  RenderOptions render;
  FaultRates faults;
  /// Each planned pose (servo::PoseListener) draws its noise, frames and
  /// faults from streams of its own (seed, pose index): a resumed session
  /// meets the same draws at a pose as an uninterrupted one.
  bool per_pose_streams = false;
};

class World {
 public:
  /// Throws std::invalid_argument when the parts do not fit together (offset
  /// count, invalid robot, non-unit laser direction, a start outside the limits).
  /// `nominal_camera` is what Camera::model() reports; `start_q` the initial readings.
  World(WorldTruth truth, vision::CameraModel nominal_camera, WorldOptions options, std::uint64_t seed,
        const Eigen::VectorXd& start_q);
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // The devices (valid as long as the world).
  servo::RobotArm& arm() { return arm_; }
  servo::PsdArray& psds() { return psds_; }
  servo::Camera& camera() { return camera_; }
  servo::Laser& laser() { return laser_; }

  const WorldTruth& truth() const { return truth_; }
  const WorldOptions& options() const { return options_; }
  servo::MotionCount motion_count() const { return count_; }
  /// Faults injected so far, by kind (psd_dropout, psd_spike, tag_occluded,
  /// false_tag, second_spot, frame_lost, move_refused, move_short).
  const std::map<std::string, int>& injected_faults() const { return injected_; }

  // Ground truth at the current pose, for tests and the report.
  Eigen::VectorXd readings() const { return q_reading_; }
  Eigen::VectorXd true_joint_variables() const;  ///< q + e + delta (FK's `joints`)
  Eigen::Isometry3d true_T_base_flange() const;
  Eigen::Isometry3d true_T_camera_fixture() const;
  kinematics::Ray<double> true_beam_fixture() const;  ///< the laser in the fixture frame
  std::vector<BeamHit> trace() const;                 ///< where the light goes (laser on or not)
  std::vector<LaserSpot> spots() const;               ///< what the camera would see lit; empty when off
  /// The noiseless readings: intensity-weighted crossing of every lit PSD.
  std::map<std::string, std::optional<records::PsdReading>> ideal_psd_readings() const;
  /// The frame the camera would take now (same as grab(), without advancing the frame counter).
  cv::Mat render_frame(std::uint64_t frame_seed) const;

 private:
  struct Arm final : servo::RobotArm, servo::MotionCounter, servo::PoseListener {
    World* w;
    explicit Arm(World* world) : w(world) {}
    int joint_count() const override;
    std::vector<std::pair<double, double>> joint_limits() const override;
    Eigen::VectorXd read_joints() override;
    Eigen::VectorXd move_to(const Eigen::VectorXd& q_target) override;
    servo::MotionCount motion_count() const override { return w->count_; }
    void pose_started(int pose_index) override { w->start_pose(pose_index); }
  };
  struct Psds final : servo::PsdArray {
    World* w;
    explicit Psds(World* world) : w(world) {}
    std::map<std::string, std::optional<records::PsdReading>> read() override;
  };
  struct Cam final : servo::Camera {
    World* w;
    explicit Cam(World* world) : w(world) {}
    cv::Mat grab() override;
    const vision::CameraModel& model() const override { return w->nominal_camera_; }
  };
  struct Las final : servo::Laser {
    World* w;
    explicit Las(World* world) : w(world) {}
    void set_on(bool on) override { w->laser_on_ = on; }
    bool is_on() const override { return w->laser_on_; }
  };

  void start_pose(int pose_index);
  bool draw_fault(double probability, const char* kind);
  cv::Mat grab_frame();

  WorldTruth truth_;
  vision::CameraModel nominal_camera_;
  WorldOptions options_;
  std::uint64_t seed_;
  CameraRenderer renderer_;
  Eigen::Vector4d plate_bounds_mm_;
  Eigen::VectorXd q_reading_, q_error_;
  bool laser_on_ = false;
  servo::MotionCount count_;
  std::uint64_t frames_ = 0;
  std::mt19937_64 joint_rng_, psd_rng_, fault_rng_;
  std::map<std::string, int> injected_;
  Arm arm_{this};
  Psds psds_{this};
  Cam camera_{this};
  Las laser_{this};
};

}  // namespace pointcal::sim
