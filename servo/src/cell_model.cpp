#include "pointcal/servo/cell_model.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/vision/camera_geometry.hpp"

namespace pointcal::servo {

void CellModel::validate() const {
  robot.validate();
  if (!laser.direction_flange.allFinite() || !(laser.direction_flange.norm() > 0) ||
      !laser.origin_flange_mm.allFinite())
    throw std::invalid_argument("cell model: laser origin/direction must be finite and the direction non-zero");
  vision::validate_camera(camera);
  if (!camera.T_flange_camera.matrix().allFinite())
    throw std::invalid_argument("cell model: camera.T_flange_camera is not finite");
  if (fixture.psds.empty()) throw std::invalid_argument("cell model: fixture '" + fixture.name + "' has no PSDs");
  for (const auto& target : fixture.targets) {
    if (target.chain.empty())
      throw std::invalid_argument("cell model: target '" + target.id + "' has an empty chain");
    for (const auto& id : target.chain)
      if (fixture.psd_index(id) < 0)
        throw std::invalid_argument("cell model: target '" + target.id + "' names unknown PSD '" + id + "'");
  }
}

kinematics::Ray<double> laser_ray_base(const CellModel& model, const Eigen::VectorXd& q) {
  const Eigen::Isometry3d T_base_flange = kinematics::flange_pose(model.robot, q);
  return {T_base_flange * model.laser.origin_flange_mm,
          T_base_flange.linear() * model.laser.direction_flange.normalized()};
}

Eigen::Isometry3d camera_pose_base(const CellModel& model, const Eigen::VectorXd& q) {
  return kinematics::flange_pose(model.robot, q) * model.camera.T_flange_camera;
}

std::vector<Eigen::Isometry3d> chain_psd_frames_base(const CellModel& model, const kinematics::Target& target,
                                                     const Eigen::Isometry3d& T_base_fixture) {
  std::vector<Eigen::Isometry3d> frames;
  for (const auto& id : target.chain) {
    const int index = model.fixture.psd_index(id);
    if (index < 0) throw std::invalid_argument("target '" + target.id + "': unknown PSD '" + id + "'");
    frames.push_back(T_base_fixture * model.fixture.psds[static_cast<std::size_t>(index)].T_fixture_psd);
  }
  return frames;
}

Eigen::Vector4d fixture_footprint_mm(const kinematics::Fixture& fixture) {
  Eigen::Vector4d box(1e300, -1e300, 1e300, -1e300);
  auto grow = [&](const Eigen::Vector3d& p) {
    box[0] = std::min(box[0], p.x());
    box[1] = std::max(box[1], p.x());
    box[2] = std::min(box[2], p.y());
    box[3] = std::max(box[3], p.y());
  };
  for (const auto& psd : fixture.psds) grow(psd.T_fixture_psd.translation());
  for (const auto& tag : fixture.tags)
    for (const auto& corner : tag.corners_fixture_mm()) grow(corner);
  return box;
}

}  // namespace pointcal::servo
