#pragma once
/// The `session:` section of a scenario (CONTRACT.md §8) and of a cell file
/// (docs/protocols/cell.md): what a calibration session is asked to do. One
/// reader for both, so `pointcal simulate` and `pointcal run` plan alike;
/// keys and defaults in data/scenarios/README.md.

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "pointcal/datasets/yaml_node.hpp"
#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/kinematics/robot_model.hpp"

namespace pointcal::datasets {

struct SessionPlan {
  std::vector<Eigen::VectorXd> view_joints;                   ///< readings from which the camera sees the fixture
  std::vector<std::pair<std::string, int>> poses_per_target;  ///< in file order
  Eigen::Vector2d distance_range_mm = Eigen::Vector2d(100.0, 250.0);  ///< laser origin to the first PSD
  Eigen::Vector2d roll_range_rad = Eigen::Vector2d(-M_PI, M_PI);      ///< about the beam
  /// session.planner: "observability" or "spread" (servo's farthest-point
  /// spread); empty: the app's default (app/simulation_job.hpp).
  std::string planner;
  /// session.model: "offsets" (the default) or "full": what the observability
  /// planner chooses the poses for (`calibrate --model`, docs/FULL_MODEL.md).
  std::string model = "offsets";
  /// session.cone_range_rad: polar angles of one-PSD targets' beams about
  /// the cone axis; absent: the planner's default (servo/pose_planner.hpp).
  std::optional<Eigen::Vector2d> cone_range_rad;
  /// session.fine_tolerance_mm: the fine servo stops when every chain
  /// reading is within this of the centre; absent: servo/fine_alignment.hpp.
  std::optional<double> fine_tolerance_mm;
};

/// Reads `session:` against the robot (view_joints: one value per joint,
/// within the limits) and the fixture (target ids). `poses_per_target` is
/// required when `poses_required` (scenarios), optional otherwise (cell
/// files: absent, the planner's default count per target). Throws
/// FileError naming the key path.
SessionPlan read_session_plan(const YamlNode& session, const kinematics::RobotModel& robot,
                              const kinematics::Fixture& fixture, bool poses_required);

}  // namespace pointcal::datasets
