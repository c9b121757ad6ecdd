#include "joint_target.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace pointcal::drivers::detail {

void check_joint_target(const std::string& device, const Eigen::VectorXd& q_target,
                        const std::vector<std::pair<double, double>>& limits) {
  if (q_target.size() != static_cast<Eigen::Index>(limits.size())) {
    throw std::invalid_argument(device + ": move_to: expected " + std::to_string(limits.size()) + " joints, got " +
                                std::to_string(q_target.size()));
  }
  for (std::size_t i = 0; i < limits.size(); ++i) {
    const double q = q_target[static_cast<Eigen::Index>(i)];
    if (!std::isfinite(q)) throw std::invalid_argument(device + ": move_to: joint " + std::to_string(i + 1) + " is not finite");
    if (q < limits[i].first || q > limits[i].second) {
      std::ostringstream s;
      s.precision(6);
      s << device << ": move_to: joint " << i + 1 << " target " << q << " rad is outside its limits [" << limits[i].first
        << ", " << limits[i].second << "]";
      throw std::invalid_argument(s.str());
    }
  }
}

}  // namespace pointcal::drivers::detail
