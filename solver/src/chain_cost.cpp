// The chain residual's cost function (chain_residual.hpp, ChainResidual::
// Evaluate): the residual and its Jacobian by the chain rule along the
// beam's path. Each step is auto-diffed on its own inputs only, with Jets of
// fixed width (the laser mount's 4, the fixture pose's 7, a PSD's incoming
// ray and deviation 10), and the steps are chained by 6 x 6 products, where
// dynamic auto-diff would run the whole path once per stride of 8
// parameters. The arm is in double with its twists, as in operator().
#include <algorithm>
#include <type_traits>

#include <ceres/jet.h>

#include "pointcal/solver/chain_residual.hpp"

namespace pointcal::solver {

namespace {

using kinematics::Ray;
using kinematics::Vector3;

/// x as input `lane` of a step (a Jet with unit derivative there), or x itself in double.
template <typename S> S input(double x, int lane) {
  if constexpr (std::is_same_v<S, double>) {
    (void)lane;
    return x;
  } else {
    return S(x, lane);
  }
}

template <typename S> Eigen::Vector3d values(const Vector3<S>& v) {
  return {value_of(v[0]), value_of(v[1]), value_of(v[2])};
}

/// A ray whose 6 coordinates (origin, direction) are inputs 0 to 5 of a step.
template <typename S> Ray<S> input_ray(const Ray<double>& ray) {
  Ray<S> out;
  for (int c = 0; c < 3; ++c) {
    out.origin[c] = input<S>(ray.origin[c], c);
    out.direction[c] = input<S>(ray.direction[c], 3 + c);
  }
  return out;
}

/// Derivative lanes [From, From + Count) of a point and a direction, stacked (6 x Count).
template <int From, int Count, int N>
Eigen::Matrix<double, 6, Count> lanes(const Vector3<ceres::Jet<double, N>>& point,
                                      const Vector3<ceres::Jet<double, N>>& direction) {
  Eigen::Matrix<double, 6, Count> out;
  for (int r = 0; r < 3; ++r) {
    out.row(r) = point[r].v.template segment<Count>(From).transpose();
    out.row(3 + r) = direction[r].v.template segment<Count>(From).transpose();
  }
  return out;
}

/// The beam at one PSD, in the PSD's drawn frame (deviated_psd: the PSD is
/// the drawn frame moved by Trans(x, y, 0) Rot([tx, ty, 0])): where it
/// crosses the deviated plane, as (x, y) in the deviated frame, and the
/// reflected ray, in the drawn frame. False as cross_plane: parallel to the
/// plane, or the plane behind the ray.
template <typename S> struct PsdStep {
  S x, y;
  Ray<S> reflected;
};

template <typename S> bool step_at_psd(const Ray<S>& drawn, const S* deviation, PsdStep<S>& out) {
  const S angle_axis[3] = {deviation[2], deviation[3], S(0)};
  kinematics::Matrix3<S> R;  // the deviated frame in the drawn one
  ceres::AngleAxisToRotationMatrix(angle_axis, R.data());
  const Vector3<S> shift(deviation[0], deviation[1], S(0));
  const Vector3<S> origin = R.transpose() * (drawn.origin - shift);
  const Vector3<S> direction = R.transpose() * drawn.direction;
  using std::abs;
  if (abs(direction.z()) < S(1e-12)) return false;
  const S t = -origin.z() / direction.z();
  if (!(t > S(0))) return false;
  out.x = origin.x() + t * direction.x();
  out.y = origin.y() + t * direction.y();
  out.reflected.origin = R * Vector3<S>(out.x, out.y, S(0)) + shift;
  out.reflected.direction = R * Vector3<S>(direction.x(), direction.y(), -direction.z());
  return true;
}

using Matrix6 = Eigen::Matrix<double, 6, 6>;

/// R on a ray's origin and on its direction.
Matrix6 both(const Eigen::Matrix3d& R) {
  Matrix6 M = Matrix6::Zero();
  M.topLeftCorner<3, 3>() = R;
  M.bottomRightCorner<3, 3>() = R;
  return M;
}

}  // namespace

ceres::CostFunction* ChainResidual::Create(const ChainResidual& residual) {
  class Cost final : public ceres::CostFunction {
   public:
    explicit Cost(const ChainResidual& r) : residual_(r) {
      set_num_residuals(r.residual_count());
      for (int size : r.block_sizes()) mutable_parameter_block_sizes()->push_back(size);
    }
    bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
      return residual_.Evaluate(parameters, residuals, jacobians);
    }

   private:
    ChainResidual residual_;
  };
  return new Cost(residual);
}

bool ChainResidual::at_evaluated(double const* const* parameters) const {
  if (!last_.valid) return false;
  std::size_t at = 0, count = 0;
  for (int size : block_sizes_) count += static_cast<std::size_t>(size);
  if (last_.values.size() != count) return false;  // (a moved-from residual keeps nothing)
  for (std::size_t b = 0; b < block_sizes_.size(); ++b)
    for (int c = 0; c < block_sizes_[b]; ++c)
      if (parameters[b][c] != last_.values[at++]) return false;
  return true;
}

bool ChainResidual::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const std::vector<int>& sizes = block_sizes_;
  const int rows = residual_count();
  // Without derivatives always evaluated: the Jet path's residual may differ
  // from the double path's in the last bit, and a caller must get the same
  // value whatever was evaluated before.
  if (!jacobians) return evaluate<false>(parameters, residuals, nullptr);
  if (!at_evaluated(parameters)) {
    // With derivatives: every block's (the next call may ask for others), kept.
    last_.valid = false;
    if (last_.jacobians.size() != sizes.size()) {  // the storage, once per cost function
      last_.residuals.resize(static_cast<std::size_t>(rows));
      last_.jacobians.resize(sizes.size());
      last_.pointers.resize(sizes.size());
      for (std::size_t b = 0; b < sizes.size(); ++b) {
        last_.jacobians[b].resize(static_cast<std::size_t>(rows * sizes[b]));
        last_.pointers[b] = last_.jacobians[b].data();
      }
    }
    last_.values.clear();
    for (std::size_t b = 0; b < sizes.size(); ++b)
      last_.values.insert(last_.values.end(), parameters[b], parameters[b] + sizes[b]);
    if (!evaluate<true>(parameters, last_.residuals.data(), last_.pointers.data())) return false;
    last_.valid = true;
  }
  std::copy(last_.residuals.begin(), last_.residuals.end(), residuals);
  for (std::size_t b = 0; b < sizes.size(); ++b)
    if (jacobians[b]) std::copy(last_.jacobians[b].begin(), last_.jacobians[b].end(), jacobians[b]);
  return true;
}

template <bool D>
bool ChainResidual::evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const int n = joint_count(), m = chain_length();
  const ArmState& arm = arm_at(parameters, D);

  // The beam in the base frame: the mount deviation through Jets of 4, the arm by its twists.
  using S4 = std::conditional_t<D, ceres::Jet<double, 4>, double>;
  S4 mount[4];
  for (int c = 0; c < 4; ++c) mount[c] = input<S4>(parameters[n + 2 + m][c], c);
  const Ray<S4> beam_flange = deviated_laser<S4>(laser_, laser_basis_, mount);
  const Eigen::Matrix3d R_flange = arm.T_base_flange.linear();
  const Ray<double> base_ray{R_flange * values(beam_flange.origin) + arm.T_base_flange.translation(),
                             R_flange * values(beam_flange.direction)};

  // Into the fixture frame: the pose's quaternion (x y z w) and translation through Jets of 7.
  using S7 = std::conditional_t<D, ceres::Jet<double, 7>, double>;
  const double* q = parameters[n];
  const double* t = parameters[n + 1];
  const Eigen::Quaternion<S7> q_base_fixture(input<S7>(q[3], 3), input<S7>(q[0], 0), input<S7>(q[1], 1),
                                             input<S7>(q[2], 2));
  const kinematics::Matrix3<S7> R_fixture_base = q_base_fixture.normalized().toRotationMatrix().transpose();
  const Vector3<S7> t_base_fixture(input<S7>(t[0], 4), input<S7>(t[1], 5), input<S7>(t[2], 6));
  const Vector3<S7> origin_fixture = R_fixture_base * (base_ray.origin.cast<S7>() - t_base_fixture);
  const Vector3<S7> direction_fixture = R_fixture_base * base_ray.direction.cast<S7>();

  if (!trace_psds<D>(parameters, {values(origin_fixture), values(direction_fixture)})) return false;
  Eigen::Map<Eigen::VectorXd>(residuals, residual_count()).noalias() = sqrt_information_.lazyProduct(raw_);
  if constexpr (D) {
    EnteringRay entering;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) entering.R_fixture_base(r, c) = R_fixture_base(r, c).a;
    entering.base = base_ray;
    entering.by_mount = both(R_flange) * lanes<0, 4>(beam_flange.origin, beam_flange.direction);
    entering.by_rotation = lanes<0, 4>(origin_fixture, direction_fixture);
    entering.by_translation = lanes<4, 3>(origin_fixture, direction_fixture);
    write_jacobians(arm, entering, jacobians);
  }
  return true;
}

template <bool D> bool ChainResidual::trace_psds(double const* const* parameters, Ray<double> ray) const {
  // At each PSD the ray into its drawn frame (a constant transform), its
  // crossing and reflection through Jets of 10 (the ray's 6, the PSD's
  // deviation 4), and back into the fixture frame. The derivatives are kept
  // with respect to the ray entering the fixture frame (T, 6 x 6) and to the
  // deviations of the PSDs passed (E), so that the readings' rows reach the
  // arm, the mount and the pose only in write_jacobians.
  const int n = joint_count(), m = chain_length(), rows = residual_count();
  using S10 = std::conditional_t<D, ceres::Jet<double, 10>, double>;
  raw_.resize(rows);
  Eigen::MatrixXd& by_entry = raw_derivative_;  // rows x 6: d(reading) / d(entering ray)
  Eigen::MatrixXd& by_deviation = whitened_;    // rows x 4 m: d(reading) / d(PSD deviations)
  Matrix6 T = Matrix6::Identity();
  std::vector<Eigen::Matrix<double, 6, 4>>& E = deviation_scratch_;
  if constexpr (D) {
    by_entry.setZero(rows, 6);
    by_deviation.setZero(rows, 4 * m);
    E.assign(static_cast<std::size_t>(m), Eigen::Matrix<double, 6, 4>::Zero());
  }
  int row = 0, reading = 0;
  for (int k = 0; k < m; ++k) {
    const Eigen::Matrix3d R_drawn = T_fixture_psd_drawn_[k].linear();
    const Eigen::Vector3d p_drawn = T_fixture_psd_drawn_[k].translation();
    const Ray<double> in_drawn{R_drawn.transpose() * (ray.origin - p_drawn), R_drawn.transpose() * ray.direction};
    S10 deviation[4];
    for (int c = 0; c < 4; ++c) deviation[c] = input<S10>(parameters[n + 2 + k][c], 6 + c);
    PsdStep<S10> at;
    if (!step_at_psd<S10>(input_ray<S10>(in_drawn), deviation, at)) return false;
    const Matrix6 into_drawn = both(R_drawn.transpose());
    if (lit_[k]) {
      raw_[row] = value_of(at.x) - readings_[reading].x();
      raw_[row + 1] = value_of(at.y) - readings_[reading].y();
      if constexpr (D) {
        for (int r = row; const S10* coordinate : {&at.x, &at.y}) {
          const Eigen::Matrix<double, 1, 6> by_ray = coordinate->v.template head<6>().transpose() * into_drawn;
          by_entry.row(r) = by_ray * T;
          for (int j = 0; j < k; ++j) by_deviation.row(r).segment<4>(4 * j) = by_ray * E[static_cast<std::size_t>(j)];
          by_deviation.row(r).segment<4>(4 * k) = coordinate->v.template tail<4>().transpose();
          ++r;
        }
      }
      row += 2;
      ++reading;
    }
    if (k + 1 == m) break;
    ray = {R_drawn * values(at.reflected.origin) + p_drawn, R_drawn * values(at.reflected.direction)};
    if constexpr (D) {
      const Eigen::Matrix<double, 6, 10> step = both(R_drawn) * lanes<0, 10>(at.reflected.origin, at.reflected.direction);
      const Matrix6 by_ray = step.leftCols<6>() * into_drawn;
      T = by_ray * T;
      for (int j = 0; j < k; ++j) E[static_cast<std::size_t>(j)] = by_ray * E[static_cast<std::size_t>(j)];
      E[static_cast<std::size_t>(k)] = step.rightCols<4>();
    }
  }
  return true;
}

void ChainResidual::write_jacobians(const ArmState& arm, const EnteringRay& entering, double** jacobians) const {
  // Whitened, and to the blocks: the entering ray is R_fixture_base (base ray - t).
  // The products are a few rows by at most 6: coefficient by coefficient
  // (lazyProduct), not through the general matrix product's blocking.
  const int n = joint_count(), m = chain_length(), rows = residual_count();
  const int laser_block = n + 2 + m, link_block = n + 3 + m;
  Eigen::MatrixXd& W_by_entry = w_by_entry_;  // rows x 6 (member scratch: no allocation per evaluation)
  Eigen::MatrixXd& W_by_base = w_by_base_;    // d(whitened) / d(base-frame ray)
  W_by_entry.noalias() = sqrt_information_.lazyProduct(raw_derivative_);
  W_by_base.noalias() = W_by_entry.lazyProduct(both(entering.R_fixture_base));
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  auto block = [&](int b, int size) { return Eigen::Map<RowMajor>(jacobians[b], rows, size); };
  // The base-frame beam's move by the twist (v, w) about p, for a parameter moving it so.
  auto twist = [&](const Eigen::Vector3d& v, const Eigen::Vector3d& w, const Eigen::Vector3d& p) {
    Eigen::Matrix<double, 6, 1> d;
    d << v + w.cross(entering.base.origin - p), w.cross(entering.base.direction);
    return d;
  };
  const Eigen::Vector3d p_flange = arm.T_base_flange.translation();
  for (int i = 0; i < n; ++i)
    if (jacobians[i]) block(i, 1).noalias() = W_by_base.lazyProduct(twist(arm.J.col(i).head<3>(), arm.J.col(i).tail<3>(), p_flange));
  if (jacobians[n]) block(n, 4).noalias() = W_by_entry.lazyProduct(entering.by_rotation);
  if (jacobians[n + 1]) block(n + 1, 3).noalias() = W_by_entry.lazyProduct(entering.by_translation);
  if (m > 0) {
    Eigen::MatrixXd& W_by_deviation = w_by_deviation_;
    W_by_deviation.noalias() = sqrt_information_.lazyProduct(whitened_);
    for (int k = 0; k < m; ++k)
      if (jacobians[n + 2 + k]) block(n + 2 + k, 4) = W_by_deviation.middleCols(4 * k, 4);
  }
  if (jacobians[laser_block]) block(laser_block, 4).noalias() = W_by_base.lazyProduct(entering.by_mount);
  if (with_links() && jacobians[link_block]) {
    auto out = block(link_block, kLinkComponents * n);
    auto link_column = [&](const Eigen::Vector3d& v, const Eigen::Vector3d& w, const Eigen::Vector3d& p, int c) {
      out.col(c).noalias() = W_by_base.lazyProduct(twist(v, w, p));
    };
    add_link_twists(arm, link_column);
  }
}

template bool ChainResidual::evaluate<true>(double const* const*, double*, double**) const;
template bool ChainResidual::evaluate<false>(double const* const*, double*, double**) const;
template bool ChainResidual::trace_psds<true>(double const* const*, kinematics::Ray<double>) const;
template bool ChainResidual::trace_psds<false>(double const* const*, kinematics::Ray<double>) const;

}  // namespace pointcal::solver
