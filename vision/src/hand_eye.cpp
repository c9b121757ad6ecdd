#include "pointcal/vision/hand_eye.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/calib3d.hpp>

#include "pointcal/kinematics/transform.hpp"
#include "pointcal/vision/camera_geometry.hpp"

namespace pointcal::vision {

namespace {

/// One corner seen in one view. Parameters: a, t_fc (T_flange_camera =
/// (Exp(a) R_fc_ref, t_fc)) and b, t_bx (T_base_fixture = (Exp(b) R_bx_ref, t_bx)).
struct HandEyeCornerError {
  HandEyeCornerError(const CameraModel& camera, const Eigen::Vector3d& p_fixture_mm, const Eigen::Vector2d& observed_px,
                     const Eigen::Isometry3d& T_flange_base, const Eigen::Matrix3d& R_fc_ref,
                     const Eigen::Matrix3d& R_bx_ref)
      : camera(camera),
        p_ref_mm(R_bx_ref * p_fixture_mm),
        observed_px(observed_px),
        T_flange_base(T_flange_base),
        R_cf_ref(R_fc_ref.transpose()) {}

  template <typename T>
  bool operator()(const T* a, const T* t_fc, const T* b, const T* t_bx, T* residual) const {
    using V3 = Eigen::Matrix<T, 3, 1>;
    const T p_ref[3] = {T(p_ref_mm.x()), T(p_ref_mm.y()), T(p_ref_mm.z())};
    T p_base[3];
    ceres::AngleAxisRotatePoint(b, p_ref, p_base);
    const V3 p_base_mm(p_base[0] + t_bx[0], p_base[1] + t_bx[1], p_base[2] + t_bx[2]);
    const V3 p_flange_mm = T_flange_base.linear().cast<T>() * p_base_mm + T_flange_base.translation().cast<T>();
    // Inverse of T_flange_camera: R^T (p - t) with R^T = R_ref^T Exp(-a).
    const T minus_a[3] = {-a[0], -a[1], -a[2]};
    const T d[3] = {p_flange_mm.x() - t_fc[0], p_flange_mm.y() - t_fc[1], p_flange_mm.z() - t_fc[2]};
    T r[3];
    ceres::AngleAxisRotatePoint(minus_a, d, r);
    const V3 p_camera_mm = R_cf_ref.cast<T>() * V3(r[0], r[1], r[2]);
    if (!(p_camera_mm.z() > T(0))) return false;
    const Eigen::Matrix<T, 2, 1> pixel = project_camera_point(camera, p_camera_mm);
    residual[0] = pixel.x() - T(observed_px.x());
    residual[1] = pixel.y() - T(observed_px.y());
    return true;
  }

  static ceres::CostFunction* Create(const CameraModel& camera, const Eigen::Vector3d& p_fixture_mm,
                                     const Eigen::Vector2d& observed_px, const Eigen::Isometry3d& T_flange_base,
                                     const Eigen::Matrix3d& R_fc_ref, const Eigen::Matrix3d& R_bx_ref) {
    return new ceres::AutoDiffCostFunction<HandEyeCornerError, 2, 3, 3, 3, 3>(
        new HandEyeCornerError(camera, p_fixture_mm, observed_px, T_flange_base, R_fc_ref, R_bx_ref));
  }

  CameraModel camera;
  Eigen::Vector3d p_ref_mm;
  Eigen::Vector2d observed_px;
  Eigen::Isometry3d T_flange_base;
  Eigen::Matrix3d R_cf_ref;
};

cv::Mat to_cv(const Eigen::Matrix3d& R) {
  cv::Mat m(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m.at<double>(r, c) = R(r, c);
  return m;
}
cv::Mat to_cv(const Eigen::Vector3d& t) { return (cv::Mat_<double>(3, 1) << t.x(), t.y(), t.z()); }

/// The refinement's parameter blocks (owned by the caller): rotation vectors a, b (rad), translations t_fc, t_bx (mm).
struct HandEyeBlocks {
  double* a;
  double* t_fc;
  double* b;
  double* t_bx;
};

/// Each view's T_camera_fixture; views with no ok pose skipped (messages); throws on a non-finite T_base_flange.
std::vector<FixturePose> view_fixture_poses(const CameraModel& camera, const kinematics::Fixture& fixture,
                                            const std::vector<HandEyeView>& views, const FixturePoseOptions& options,
                                            HandEyeResult& result) {
  std::vector<FixturePose> poses;
  for (std::size_t i = 0; i < views.size(); ++i) {
    if (!views[i].T_base_flange.matrix().allFinite())
      throw std::invalid_argument("hand-eye: view " + std::to_string(i) + " has a non-finite T_base_flange");
    FixturePose pose = estimate_fixture_pose(camera, fixture, views[i].detections, options);
    if (pose.status != PoseStatus::ok) {
      result.messages.push_back("view " + std::to_string(i) + " skipped: fixture pose " + to_string(pose.status));
      continue;
    }
    result.views_used.push_back(static_cast<int>(i));
    poses.push_back(std::move(pose));
  }
  return poses;
}

/// Park's closed-form T_flange_camera (mm) from the used views' poses; non-finite when it fails.
Eigen::Isometry3d park_flange_camera(const std::vector<HandEyeView>& views, const std::vector<int>& views_used,
                                     const std::vector<FixturePose>& poses) {
  std::vector<cv::Mat> R_base_flange, t_base_flange, R_camera_fixture, t_camera_fixture;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const auto& T_bf = views[views_used[k]].T_base_flange;
    R_base_flange.push_back(to_cv(Eigen::Matrix3d(T_bf.linear())));
    t_base_flange.push_back(to_cv(Eigen::Vector3d(T_bf.translation())));
    R_camera_fixture.push_back(to_cv(Eigen::Matrix3d(poses[k].T_camera_fixture.linear())));
    t_camera_fixture.push_back(to_cv(Eigen::Vector3d(poses[k].T_camera_fixture.translation())));
  }
  cv::Mat R_fc_cv, t_fc_cv;
  cv::calibrateHandEye(R_base_flange, t_base_flange, R_camera_fixture, t_camera_fixture, R_fc_cv, t_fc_cv,
                       cv::CALIB_HAND_EYE_PARK);
  Eigen::Isometry3d T_fc = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T_fc.linear()(r, c) = R_fc_cv.at<double>(r, c);
    T_fc.translation()(r) = t_fc_cv.at<double>(r);
  }
  return T_fc;
}

/// Start of T_base_fixture (mm): the views' estimates averaged (quaternions aligned in sign).
Eigen::Isometry3d mean_base_fixture(const std::vector<HandEyeView>& views, const std::vector<int>& views_used,
                                    const std::vector<FixturePose>& poses, const Eigen::Isometry3d& T_fc) {
  Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
  Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
  Eigen::Quaterniond q_first;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const Eigen::Isometry3d T_bx = views[views_used[k]].T_base_flange * T_fc * poses[k].T_camera_fixture;
    Eigen::Quaterniond q(T_bx.linear());
    if (k == 0) q_first = q;
    if (q.coeffs().dot(q_first.coeffs()) < 0) q.coeffs() *= -1;
    q_sum += q.coeffs();
    t_sum += T_bx.translation();
  }
  Eigen::Isometry3d T_bx = Eigen::Isometry3d::Identity();
  T_bx.linear() = Eigen::Quaterniond(q_sum.normalized()).toRotationMatrix();
  T_bx.translation() = t_sum / static_cast<double>(poses.size());
  return T_bx;
}

/// One reprojection residual (px) per corner of the tags each view's pose used; returns the number of corners.
int add_corner_residuals(ceres::Problem& problem, const CameraModel& camera, const kinematics::Fixture& fixture,
                         const std::vector<HandEyeView>& views, const std::vector<int>& views_used,
                         const std::vector<FixturePose>& poses, const Eigen::Matrix3d& R_fc_ref,
                         const Eigen::Matrix3d& R_bx_ref, const HandEyeBlocks& x) {
  int n_corners = 0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const auto& view = views[views_used[k]];
    const Eigen::Isometry3d T_flange_base = view.T_base_flange.inverse();
    for (const auto& det : view.detections) {
      const auto& used = poses[k].tags_used;
      if (std::find(used.begin(), used.end(), det.id) == used.end()) continue;  // rejected by the pose step
      const auto tag = std::find_if(fixture.tags.begin(), fixture.tags.end(), [&](auto& t) { return t.id == det.id; });
      const auto corners = tag->corners_fixture_mm();
      for (int c = 0; c < 4; ++c) {
        problem.AddResidualBlock(
            HandEyeCornerError::Create(camera, corners[c], det.corners_px[c], T_flange_base, R_fc_ref, R_bx_ref),
            nullptr, x.a, x.t_fc, x.b, x.t_bx);
        ++n_corners;
      }
    }
  }
  return n_corners;
}

/// Solves the joint refinement of T_flange_camera and T_base_fixture.
ceres::Solver::Summary solve_refinement(ceres::Problem& problem, int max_iterations) {
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = max_iterations;
  solver_options.function_tolerance = 1e-14;
  solver_options.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  return summary;
}

/// The refined T_flange_camera and T_base_fixture (Exp(a) R_ref, t in mm), the corners' px RMS and convergence.
void set_refined_poses(HandEyeResult& result, const HandEyeBlocks& x, const Eigen::Matrix3d& R_fc_ref,
                       const Eigen::Matrix3d& R_bx_ref, const ceres::Solver::Summary& summary, int n_corners) {
  const double* a = x.a;
  const double* t_fc = x.t_fc;
  const double* b = x.b;
  const double* t_bx = x.t_bx;
  result.T_flange_camera.linear() = kinematics::rotation_from_vector(Eigen::Vector3d(a[0], a[1], a[2])) * R_fc_ref;
  result.T_flange_camera.translation() = Eigen::Vector3d(t_fc[0], t_fc[1], t_fc[2]);
  result.T_base_fixture.linear() = kinematics::rotation_from_vector(Eigen::Vector3d(b[0], b[1], b[2])) * R_bx_ref;
  result.T_base_fixture.translation() = Eigen::Vector3d(t_bx[0], t_bx[1], t_bx[2]);
  result.reprojection_rms_px = std::sqrt(2.0 * summary.final_cost / n_corners);
  result.converged = summary.termination_type == ceres::CONVERGENCE;
  if (!result.converged) result.messages.push_back("refinement: " + summary.message);
}

/// Covariance of T_flange_camera's (a rad, t_fc mm) from the Jacobian and the residual-estimated corner noise.
void set_covariance(HandEyeResult& result, ceres::Problem& problem, const HandEyeBlocks& x,
                    const ceres::Solver::Summary& summary, int n_corners) {
  double* a = x.a;
  double* t_fc = x.t_fc;
  const int n_residuals = 2 * n_corners;
  ceres::Covariance::Options covariance_options;
  covariance_options.algorithm_type = ceres::DENSE_SVD;
  ceres::Covariance covariance(covariance_options);
  std::vector<std::pair<const double*, const double*>> blocks = {{a, a}, {a, t_fc}, {t_fc, t_fc}};
  if (covariance.Compute(blocks, &problem)) {
    double c[36];
    covariance.GetCovarianceMatrix({a, t_fc}, c);
    const double sigma2 = 2.0 * summary.final_cost / std::max(1, n_residuals - 12);
    result.covariance = sigma2 * Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(c);
  } else {
    result.messages.push_back("hand-eye covariance: the problem is rank deficient (too little rotation?)");
  }
}

}  // namespace

HandEyeResult calibrate_hand_eye(const CameraModel& camera, const kinematics::Fixture& fixture,
                                 const std::vector<HandEyeView>& views, const HandEyeOptions& options) {
  validate_camera(camera);
  if (views.size() < 3)
    throw std::invalid_argument("hand-eye: needs at least 3 views, got " + std::to_string(views.size()));
  HandEyeResult result;
  const std::vector<FixturePose> poses = view_fixture_poses(camera, fixture, views, options.pose, result);
  if (poses.size() < 3) {
    result.messages.push_back("fewer than 3 views with a fixture pose: no hand-eye estimate");
    return result;
  }

  const Eigen::Isometry3d T_fc = park_flange_camera(views, result.views_used, poses);
  if (!T_fc.matrix().allFinite()) {
    result.messages.push_back("Park's method failed (views with too little rotation between them?)");
    return result;
  }
  result.T_flange_camera_park = T_fc;
  const Eigen::Isometry3d T_bx = mean_base_fixture(views, result.views_used, poses, T_fc);

  // The blocks stay locals here: Ceres' covariance orders them by address.
  const Eigen::Matrix3d R_fc_ref = T_fc.linear(), R_bx_ref = T_bx.linear();
  double a[3] = {0, 0, 0}, b[3] = {0, 0, 0};
  double t_fc[3] = {T_fc.translation().x(), T_fc.translation().y(), T_fc.translation().z()};
  double t_bx[3] = {T_bx.translation().x(), T_bx.translation().y(), T_bx.translation().z()};
  const HandEyeBlocks x{a, t_fc, b, t_bx};
  ceres::Problem problem;
  const int n_corners =
      add_corner_residuals(problem, camera, fixture, views, result.views_used, poses, R_fc_ref, R_bx_ref, x);
  const ceres::Solver::Summary summary = solve_refinement(problem, options.max_iterations);
  set_refined_poses(result, x, R_fc_ref, R_bx_ref, summary, n_corners);
  set_covariance(result, problem, x, summary, n_corners);
  return result;
}

}  // namespace pointcal::vision
