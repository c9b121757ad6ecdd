// The chain residual at any scalar (chain_residual.hpp, ChainResidual::
// operator()) and its cost function through Ceres' dynamic auto-diff
// (CreateAutoDiff): the second implementation of the Jacobian, which the
// tests compare Create's (chain_cost.cpp) with. The arm runs in double and
// enters through its joint twists, as in Create's.
#include "pointcal/solver/chain_residual.hpp"

#include <ceres/dynamic_autodiff_cost_function.h>

namespace pointcal::solver {

template <typename T> bool ChainResidual::operator()(T const* const* parameters, T* residuals) const {
  const int n = joint_count(), m = chain_length();
  // The arm in double, its derivative by the joint twists: the beam's
  // velocity for joint i is z_i x (x - o_i) (the geometric Jacobian), exact,
  // and far cheaper than forward kinematics on Jets (which auto-diff would
  // repeat for every Jet stride, most of them not touching the arm). The
  // strides of one evaluation share the arm (ArmState).
  constexpr bool derivatives = !std::is_same_v<T, double>;
  const ArmState& arm = arm_at(parameters, derivatives);
  const Eigen::Isometry3d& T_base_flange = arm.T_base_flange;
  const kinematics::Ray<T> beam_flange = deviated_laser<T>(laser_, laser_basis_, parameters[n + 2 + m]);
  kinematics::Ray<T> beam_base{T_base_flange.linear() * beam_flange.origin + T_base_flange.translation(),
                               T_base_flange.linear() * beam_flange.direction};
  if constexpr (derivatives) {
    const kinematics::Matrix6X& J = arm.J;
    Eigen::Vector3d origin, direction;
    for (int c = 0; c < 3; ++c) {
      origin[c] = value_of(beam_base.origin[c]);
      direction[c] = value_of(beam_base.direction[c]);
    }
    // Moves the beam by the twist (v, w) about point p (base frame) times the derivative part of x.
    auto add_twist = [&](const Eigen::Vector3d& v, const Eigen::Vector3d& w, const Eigen::Vector3d& p, const T& x) {
      const T dx = x - T(value_of(x));  // its derivative part only
      const Eigen::Vector3d d_origin = v + w.cross(origin - p);
      const Eigen::Vector3d d_direction = w.cross(direction);
      for (int c = 0; c < 3; ++c) {
        beam_base.origin[c] += d_origin[c] * dx;
        beam_base.direction[c] += d_direction[c] * dx;
      }
    };
    const Eigen::Vector3d p_flange = T_base_flange.translation();
    for (int i = 0; i < n; ++i) add_twist(J.col(i).head<3>(), J.col(i).tail<3>(), p_flange, parameters[i][0]);
    if (with_links()) {
      const T* links = parameters[n + 3 + m];
      auto add_link_twist = [&](const Eigen::Vector3d& v, const Eigen::Vector3d& w, const Eigen::Vector3d& p, int c) {
        add_twist(v, w, p, links[c]);
      };
      add_link_twists(arm, add_link_twist);
    }
  }

  const Eigen::Quaternion<T> q_base_fixture(parameters[n][3], parameters[n][0], parameters[n][1], parameters[n][2]);
  kinematics::Isometry3<T> T_base_fixture = kinematics::Isometry3<T>::Identity();
  T_base_fixture.linear() = q_base_fixture.normalized().toRotationMatrix();
  T_base_fixture.translation() = kinematics::Vector3<T>(parameters[n + 1][0], parameters[n + 1][1], parameters[n + 1][2]);
  std::vector<kinematics::Isometry3<T>> T_base_psd;
  T_base_psd.reserve(static_cast<std::size_t>(m));
  for (int k = 0; k < m; ++k)
    T_base_psd.push_back(T_base_fixture * deviated_psd<T>(T_fixture_psd_drawn_[k], parameters[n + 2 + k]));

  std::vector<Eigen::Matrix<T, 2, 1>> crossings(static_cast<std::size_t>(m));
  std::vector<kinematics::Vector3<T>> points(static_cast<std::size_t>(m));
  if (kinematics::trace_chain<T>(beam_base, T_base_psd, crossings, points) < m) return false;

  Eigen::Matrix<T, Eigen::Dynamic, 1> raw(residual_count());
  int row = 0, reading = 0;
  for (int k = 0; k < m; ++k) {
    if (!lit_[k]) continue;
    raw.template segment<2>(row) = crossings[k] - readings_[reading++].cast<T>();
    row += 2;
  }
  Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, 1>>(residuals, residual_count()) =
      sqrt_information_.cast<T>() * raw;
  return true;
}

ceres::CostFunction* ChainResidual::CreateAutoDiff(const ChainResidual& residual) {
  auto* cost = new ceres::DynamicAutoDiffCostFunction<ChainResidual, kStride>(new ChainResidual(residual));
  for (int size : residual.block_sizes()) cost->AddParameterBlock(size);
  cost->SetNumResiduals(residual.residual_count());
  return cost;
}

}  // namespace pointcal::solver
