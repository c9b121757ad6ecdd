#include "pointcal/servo/fixture_localisation.hpp"

#include <stdexcept>

#include <Eigen/Cholesky>

#include "pointcal/kinematics/transform.hpp"

namespace pointcal::servo {

std::optional<FixtureView> fixture_view(const CellModel& model, const Eigen::VectorXd& q_view,
                                        const vision::FixturePose& pose, const FixtureFusionOptions& options,
                                        std::string* why) {
  auto fail = [&](std::string reason) -> std::optional<FixtureView> {
    if (why) *why = std::move(reason);
    return std::nullopt;
  };
  switch (pose.status) {
    case vision::PoseStatus::ok:
    case vision::PoseStatus::inconsistent: break;
    case vision::PoseStatus::ambiguous:
      if (pose.alternative_rms_px > options.ambiguity_ratio * std::max(pose.reprojection_rms_px, 0.05)) break;
      return fail("one tag only and its two planar poses fit alike");
    case vision::PoseStatus::no_tags: return fail("no fixture tag seen");
    case vision::PoseStatus::failed:
      return fail("fixture pose failed" + (pose.messages.empty() ? std::string() : ": " + pose.messages.front()));
  }
  FixtureView view;
  view.joints = q_view;
  view.T_camera_fixture = pose.T_camera_fixture;
  const Eigen::Isometry3d T_base_camera = camera_pose_base(model, q_view);
  view.T_base_fixture = T_base_camera * pose.T_camera_fixture;
  Matrix6d B = Matrix6d::Zero();
  B.topLeftCorner<3, 3>() = T_base_camera.linear();
  B.bottomRightCorner<3, 3>() = T_base_camera.linear();
  view.covariance_base = B * pose.covariance * B.transpose();
  view.covariance_base.topLeftCorner<3, 3>().diagonal().array() += options.model_sigma_rad * options.model_sigma_rad;
  view.covariance_base.bottomRightCorner<3, 3>().diagonal().array() += options.model_sigma_mm * options.model_sigma_mm;
  view.tags_used = pose.tags_used;
  return view;
}

std::optional<FixtureView> fixture_view_from_image(const CellModel& model, vision::TagDetector& detector,
                                                   const cv::Mat& image, const Eigen::VectorXd& q_view,
                                                   const FixtureFusionOptions& options, std::string* why) {
  const auto detections = detector.detect(image);
  const auto pose = vision::estimate_fixture_pose(model.camera, model.fixture, detections);
  return fixture_view(model, q_view, pose, options, why);
}

FusedFixture fuse_fixture_views(const std::vector<FixtureView>& views) {
  if (views.empty()) throw std::invalid_argument("fuse_fixture_views: no views");
  FusedFixture fused;
  fused.T_base_fixture = views.front().T_base_fixture;
  for (int iteration = 0; iteration < 3; ++iteration) {
    Matrix6d information = Matrix6d::Zero();
    Eigen::Matrix<double, 6, 1> weighted = Eigen::Matrix<double, 6, 1>::Zero();
    for (const auto& v : views) {
      Eigen::Matrix<double, 6, 1> x;
      x.head<3>() = kinematics::rotation_vector(v.T_base_fixture.linear() * fused.T_base_fixture.linear().transpose());
      x.tail<3>() = v.T_base_fixture.translation() - fused.T_base_fixture.translation();
      const Matrix6d W = v.covariance_base.ldlt().solve(Matrix6d::Identity());
      information += W;
      weighted += W * x;
    }
    const Eigen::Matrix<double, 6, 1> dx = information.ldlt().solve(weighted);
    fused.T_base_fixture.linear() = kinematics::rotation_from_vector(dx.head<3>()) * fused.T_base_fixture.linear();
    fused.T_base_fixture.translation() += dx.tail<3>();
    fused.covariance_base = information.ldlt().solve(Matrix6d::Identity());
    if (dx.norm() < 1e-12) break;
  }
  return fused;
}

}  // namespace pointcal::servo
