#include "pointcal/vision/pnp.hpp"

#include <cmath>
#include <stdexcept>

#include <ceres/ceres.h>
#include <opencv2/calib3d.hpp>

#include "pointcal/kinematics/transform.hpp"
#include "pointcal/vision/camera_geometry.hpp"
#include "pointcal/vision/reprojection_error.hpp"

namespace pointcal::vision {

namespace {

void check(const PointCorrespondences& c) {
  if (c.points_mm.size() != c.pixels_px.size())
    throw std::invalid_argument("PnP: " + std::to_string(c.points_mm.size()) + " points but " +
                                std::to_string(c.pixels_px.size()) + " pixels");
  if (c.points_mm.size() < 4)
    throw std::invalid_argument("PnP: needs at least 4 points, got " + std::to_string(c.points_mm.size()));
  for (std::size_t i = 0; i < c.points_mm.size(); ++i)
    if (!c.points_mm[i].allFinite() || !c.pixels_px[i].allFinite())
      throw std::invalid_argument("PnP: correspondence " + std::to_string(i) + " is not finite");
}

bool is_planar(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
  const Eigen::Vector3d s = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues();
  return s(0) <= 1e-12 * s(2);
}

double rms_px(const CameraModel& camera, const PointCorrespondences& c, const Eigen::Isometry3d& T) {
  double sum = 0;
  for (std::size_t i = 0; i < c.points_mm.size(); ++i) {
    const auto pixel = project_fixture_point(camera, T, c.points_mm[i]);
    if (!pixel) return std::numeric_limits<double>::infinity();
    sum += (*pixel - c.pixels_px[i]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(c.points_mm.size()));
}

}  // namespace

PnpSolution refine_pose(const CameraModel& camera, const PointCorrespondences& c,
                        const Eigen::Isometry3d& T_initial, int max_iterations) {
  check(c);
  const Eigen::Matrix3d R_ref = T_initial.linear();
  double w[3] = {0, 0, 0};
  double t[3] = {T_initial.translation().x(), T_initial.translation().y(), T_initial.translation().z()};
  ceres::Problem problem;
  for (std::size_t i = 0; i < c.points_mm.size(); ++i)
    problem.AddResidualBlock(CornerReprojectionError::Create(camera, c.points_mm[i], c.pixels_px[i], R_ref), nullptr,
                             w, t);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = max_iterations;
  options.function_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  options.gradient_tolerance = 1e-16;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  PnpSolution out;
  out.T_camera_object.linear() = kinematics::rotation_from_vector(Eigen::Vector3d(w[0], w[1], w[2])) * R_ref;
  out.T_camera_object.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  out.rms_px = rms_px(camera, c, out.T_camera_object);
  return out;
}

std::vector<PnpSolution> solve_pnp_closed_form(const CameraModel& camera, const PointCorrespondences& c) {
  check(c);
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (std::size_t i = 0; i < c.points_mm.size(); ++i) {
    object.emplace_back(c.points_mm[i].x(), c.points_mm[i].y(), c.points_mm[i].z());
    image.emplace_back(c.pixels_px[i].x(), c.pixels_px[i].y());
  }
  const cv::Matx33d K(camera.fx_px, 0, camera.cx_px, 0, camera.fy_px, camera.cy_px, 0, 0, 1);
  const std::vector<double> distortion(camera.distortion.begin(), camera.distortion.end());
  std::vector<cv::Mat> rvecs, tvecs;
  const auto method = is_planar(c.points_mm) ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_SQPNP;
  try {
    cv::solvePnPGeneric(object, image, K, distortion, rvecs, tvecs, false, method);
  } catch (const cv::Exception&) {
    rvecs.clear();  // degenerate input (e.g. collinear points): no candidate
  }
  std::vector<PnpSolution> out;
  for (std::size_t k = 0; k < rvecs.size(); ++k) {
    PnpSolution s;
    const Eigen::Vector3d r(rvecs[k].at<double>(0), rvecs[k].at<double>(1), rvecs[k].at<double>(2));
    s.T_camera_object.linear() = kinematics::rotation_from_vector(r);
    s.T_camera_object.translation() =
        Eigen::Vector3d(tvecs[k].at<double>(0), tvecs[k].at<double>(1), tvecs[k].at<double>(2));
    s.rms_px = rms_px(camera, c, s.T_camera_object);
    if (std::isfinite(s.rms_px)) out.push_back(s);
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.rms_px < b.rms_px; });
  return out;
}

std::vector<PnpSolution> solve_pnp_refined(const CameraModel& camera, const PointCorrespondences& c,
                                           int max_iterations) {
  const auto candidates = solve_pnp_closed_form(camera, c);
  std::vector<PnpSolution> out;
  for (const auto& candidate : candidates) {
    // A far worse closed-form candidate is the mirror solution of a well
    // conditioned view: not worth refining.
    // With 4 points (one tag) both are kept: that ambiguity is real.
    if (!out.empty() && c.points_mm.size() > 4 && candidate.rms_px > 4 * candidates.front().rms_px + 0.5) continue;
    PnpSolution refined = refine_pose(camera, c, candidate.T_camera_object, max_iterations);
    if (std::isfinite(refined.rms_px)) out.push_back(refined);
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.rms_px < b.rms_px; });
  return out;
}

Eigen::Matrix<double, 6, 6> pose_information(const CameraModel& camera, const PointCorrespondences& c,
                                             const Eigen::Isometry3d& T) {
  check(c);
  using Jet = ceres::Jet<double, 6>;
  Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
  Jet w[3], t[3];
  for (int k = 0; k < 3; ++k) {
    w[k] = Jet(0.0, k);
    t[k] = Jet(T.translation()(k), 3 + k);
  }
  for (std::size_t i = 0; i < c.points_mm.size(); ++i) {
    const CornerReprojectionError error(camera, c.points_mm[i], c.pixels_px[i], T.linear());
    Jet residual[2];
    if (!error(w, t, residual)) continue;
    Eigen::Matrix<double, 2, 6> J;
    J.row(0) = residual[0].v.transpose();
    J.row(1) = residual[1].v.transpose();
    JtJ += J.transpose() * J;
  }
  return JtJ;
}

}  // namespace pointcal::vision
