#pragma once
// The servo's own: the order in which planned poses are visited, shared by
// the spread planner (pose_planner.cpp) and the observability planner.

#include <vector>

#include <Eigen/Core>

#include "pointcal/servo/pose_planner.hpp"

namespace pointcal::servo::detail {

/// Appends `chosen` to `poses` in nearest-neighbour order from `q_reference`
/// (joint-space distance; ties go to the earlier pose), which keeps each
/// transfer move short.
void append_nearest_neighbour_tour(const std::vector<PlannedPose>& chosen, const Eigen::VectorXd& q_reference,
                                   std::vector<PlannedPose>& poses);

}  // namespace pointcal::servo::detail
