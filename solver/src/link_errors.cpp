#include "pointcal/solver/link_errors.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/QR>

namespace pointcal::solver {

namespace {
constexpr const char* kComponentNames[kLinkComponents] = {"x", "y", "z", "tilt_u", "tilt_v"};

Eigen::Matrix3d hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d K;
  K << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return K;
}
}  // namespace

std::string link_parameter_name(int joint, int component) {
  return "origin_" + std::to_string(joint + 1) + "." + kComponentNames[component];
}

std::vector<LinkParameter> link_parameter_list(int joints) {
  std::vector<LinkParameter> list;
  for (int i = 0; i < joints; ++i)
    for (int k = 0; k < kLinkComponents; ++k) {
      LinkParameter p;
      p.name = link_parameter_name(i, k);
      p.joint = i;
      p.component = k;
      list.push_back(p);
    }
  return list;
}

std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> link_tilt_axes(const kinematics::RobotModel& robot) {
  const kinematics::RobotModel general = kinematics::to_general_chain(robot);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> axes;
  for (const kinematics::JointDh& j : general.joints) axes.push_back(kinematics::axis_perpendiculars(j.axis));
  return axes;
}

Eigen::Isometry3d origin_correction(const double* values, const std::pair<Eigen::Vector3d, Eigen::Vector3d>& axes) {
  Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
  E.translation() = Eigen::Vector3d(values[0], values[1], values[2]);
  const Eigen::Vector3d r = values[3] * axes.first + values[4] * axes.second;
  if (r.norm() > 0) E.linear() = Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix();
  return E;
}

std::vector<Eigen::Isometry3d> origin_corrections_of(const kinematics::RobotModel& robot,
                                                     const std::vector<double>& values) {
  const int n = robot.joint_count();
  if (static_cast<int>(values.size()) != kLinkComponents * n)
    throw std::invalid_argument("origin corrections: " + std::to_string(values.size()) + " origin errors for " +
                                std::to_string(n) + " joints (" + std::to_string(kLinkComponents * n) + " expected)");
  const auto axes = link_tilt_axes(robot);
  std::vector<Eigen::Isometry3d> E;
  for (int i = 0; i < n; ++i)
    E.push_back(origin_correction(&values[static_cast<std::size_t>(kLinkComponents * i)], axes[static_cast<std::size_t>(i)]));
  return E;
}

Eigen::Matrix3d so3_right_jacobian(const Eigen::Vector3d& r) {
  const double t = r.norm();
  const Eigen::Matrix3d K = hat(r);
  if (t < 1e-6) return Eigen::Matrix3d::Identity() - 0.5 * K + K * K / 6.0;
  return Eigen::Matrix3d::Identity() - (1.0 - std::cos(t)) / (t * t) * K + (t - std::sin(t)) / (t * t * t) * K * K;
}

BaseParameterSelection select_base_parameters(const Eigen::MatrixXd& J_in, const std::vector<int>& order, double tolerance) {
  Eigen::MatrixXd J = J_in;
  for (Eigen::Index c = 0; c < J.cols(); ++c)
    if (J.col(c).norm() > 0) J.col(c).normalize();
  BaseParameterSelection out;
  std::vector<Eigen::VectorXd> basis;
  for (int c : order) {
    Eigen::VectorXd v = J.col(c);
    for (int pass = 0; pass < 2; ++pass)  // twice: Gram-Schmidt loses orthogonality once
      for (const Eigen::VectorXd& b : basis) v -= b.dot(v) * b;
    if (v.norm() > tolerance) {
      basis.push_back(v.normalized());
      out.kept.push_back(c);
    } else {
      out.held.push_back(c);
    }
  }
  Eigen::MatrixXd J_kept(J.rows(), static_cast<Eigen::Index>(out.kept.size()));
  for (std::size_t k = 0; k < out.kept.size(); ++k) J_kept.col(static_cast<Eigen::Index>(k)) = J.col(out.kept[k]);
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(J_kept);
  for (int c : out.held) {
    const Eigen::VectorXd x = out.kept.empty() ? Eigen::VectorXd() : Eigen::VectorXd(qr.solve(Eigen::VectorXd(J.col(c))));
    Eigen::VectorXd direction = Eigen::VectorXd::Zero(J.cols());
    direction[c] = 1.0;
    for (std::size_t k = 0; k < out.kept.size(); ++k) direction[out.kept[k]] = -x[static_cast<Eigen::Index>(k)];
    out.null_directions.push_back(direction.normalized());
  }
  return out;
}

}  // namespace pointcal::solver
