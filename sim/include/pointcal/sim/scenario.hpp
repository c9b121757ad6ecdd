#pragma once
/// The simulator's world as a file (CONTRACT.md §8; every key and default in
/// data/scenarios/README.md): the nominal sections the pipeline is told, the
/// `truth:` the simulator runs, the session plan, the seed, and optional
/// `sim:` settings for the hardware's behaviour and the images.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/datasets/session_plan.hpp"
#include "pointcal/datasets/yaml_node.hpp"
#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/kinematics/laser_beam.hpp"
#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/records/record.hpp"
#include "pointcal/sim/world.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::sim {

/// A PSD as really built, where it differs from the drawing.
struct PsdTruth {
  std::string id;
  Eigen::Isometry3d T_fixture_psd = Eigen::Isometry3d::Identity();
};

struct ScenarioTruth {
  Eigen::VectorXd joint_offsets_rad;                     ///< delta, one per joint
  Eigen::Isometry3d T_base_fixture = Eigen::Isometry3d::Identity();
  std::optional<kinematics::LaserBeam> laser;            ///< absent: the nominal mount
  std::optional<Eigen::Isometry3d> T_flange_camera;      ///< absent: the nominal hand-eye
  std::vector<PsdTruth> psds;                            ///< the rest get drawn manufacturing errors
  /// The real arm (`truth.robot`, a robot section of the same joint count):
  /// its geometry moves the simulated arm while the pipeline is told the
  /// nominal `robot`; absent: the nominal table (only the offsets are off).
  std::optional<kinematics::RobotModel> robot;
};

/// What the session is asked to do (datasets/session_plan.hpp: the same
/// reader as a cell file's).
using SessionPlan = datasets::SessionPlan;

struct Scenario {
  std::string file;                    ///< where it was read from, for messages
  kinematics::RobotModel robot;        ///< nominal
  kinematics::LaserBeam laser;         ///< nominal mount
  vision::CameraModel camera;          ///< nominal intrinsics and hand-eye
  kinematics::Fixture fixture;         ///< the drawing
  records::HardwareNoise noise;          ///< joint repeatability and PSD noise
  ScenarioTruth truth;
  SessionPlan session;
  std::uint64_t seed = 1;
  WorldOptions world;                  ///< sim: settings (noise fields mirror `noise:`)
  /// sim.psd_centre_error_mm and sim.psd_tilt_error_rad: the largest drawn
  /// manufacturing error of each PSD not in truth.psds. 0 unless the scenario
  /// asks (CONTRACT.md §8: the world is what the scenario says).
  double psd_centre_error_mm = 0.0;
  double psd_tilt_error_rad = 0.0;
};

/// Reads and validates a scenario file; errors are datasets::FileError
/// naming the file and key path.
Scenario load_scenario(const std::filesystem::path& path);
/// The same from a parsed document (its root).
Scenario read_scenario(const datasets::YamlNode& root);

/// The drawing with manufacturing errors: PSDs listed in `given` take that
/// frame; every other PSD's electrical centre moves in its plane by a
/// uniformly drawn distance in [0, max_centre_mm] in a random direction and
/// its normal tilts by [0, max_tilt_rad] about a random in-plane axis.
/// Throws std::invalid_argument for a given id not on the drawing.
kinematics::Fixture manufactured_fixture(const kinematics::Fixture& drawing, const std::vector<PsdTruth>& given,
                                         double max_centre_mm, double max_tilt_rad, std::uint64_t seed);

/// The true world of a scenario (manufacturing errors drawn from its seed).
WorldTruth world_truth(const Scenario& scenario);

/// The simulated cell, its readings at session.view_joints[0] (or the
/// middle of the limits when none are given), laser off.
std::unique_ptr<World> make_world(const Scenario& scenario);

}  // namespace pointcal::sim
