#pragma once
/// The drivers' own last check of a commanded joint target, applied on our
/// side whatever the session's guard already did: the right size, finite,
/// inside the controller's joint limits. Private to drivers/src.

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace pointcal::drivers::detail {

/// Throws std::invalid_argument "<device>: move_to: ..." naming the joint and
/// its limits when `q_target` is not a safe target for `limits` (rad).
void check_joint_target(const std::string& device, const Eigen::VectorXd& q_target,
                        const std::vector<std::pair<double, double>>& limits);

}  // namespace pointcal::drivers::detail
