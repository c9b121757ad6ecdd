#pragma once
/// Files holding one contract section at their top level (CONTRACT.md §7):
/// `--robot FILE` holds `robot:`, `--camera FILE` `camera:`, and so on.

#include <filesystem>

#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/kinematics/laser_beam.hpp"
#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::datasets {

kinematics::RobotModel load_robot_file(const std::filesystem::path& path);
vision::CameraModel load_camera_file(const std::filesystem::path& path);
kinematics::Fixture load_fixture_file(const std::filesystem::path& path);
kinematics::LaserBeam load_laser_file(const std::filesystem::path& path);

}  // namespace pointcal::datasets
