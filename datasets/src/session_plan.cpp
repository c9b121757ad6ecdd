#include "pointcal/datasets/session_plan.hpp"

#include <cmath>

namespace pointcal::datasets {
namespace {

Eigen::Vector2d range(const YamlNode& node) {
  const Eigen::Vector2d r = node.as_vector2();
  if (!(r[0] <= r[1])) node.fail("[min, max] with min <= max");
  return r;
}

template <typename F> void optional_key(const YamlNode& map, const std::string& key, F&& read) {
  if (auto child = map.optional(key)) read(*child);
}

}  // namespace

SessionPlan read_session_plan(const YamlNode& session, const kinematics::RobotModel& robot,
                              const kinematics::Fixture& fixture, bool poses_required) {
  SessionPlan plan;
  const auto n = static_cast<std::size_t>(robot.joint_count());
  for (const auto& q : session["view_joints"].elements()) {
    const Eigen::VectorXd joints = q.as_doubles(n);
    if (!robot.within_limits(joints)) q.fail("joint readings within the robot's limits");
    plan.view_joints.push_back(joints);
  }
  if (plan.view_joints.empty()) session["view_joints"].fail("at least one joint reading");
  const auto per_target = poses_required ? std::optional<YamlNode>(session["poses_per_target"])
                                         : session.optional("poses_per_target");
  if (per_target) {
    for (const auto& [target, count] : per_target->entries()) {
      if (fixture.target_index(target) < 0) (*per_target)[target].fail("a target id of the fixture (key '" + target + "')");
      const int c = count.as_int();
      if (c < 0) count.fail("a count >= 0");
      plan.poses_per_target.emplace_back(target, c);
    }
  }
  optional_key(session, "distance_range_mm", [&](const auto& v) {
    plan.distance_range_mm = range(v);
    if (!(plan.distance_range_mm[0] > 0)) v.fail("distances > 0");
  });
  optional_key(session, "roll_range_rad", [&](const auto& v) { plan.roll_range_rad = range(v); });
  optional_key(session, "cone_range_rad", [&](const auto& v) {
    plan.cone_range_rad = range(v);
    if (!((*plan.cone_range_rad)[0] >= 0 && (*plan.cone_range_rad)[1] < M_PI / 2)) v.fail("polar angles in [0, pi/2)");
  });
  optional_key(session, "fine_tolerance_mm", [&](const auto& v) {
    const double t = v.as_double();
    if (!(t > 0) || !std::isfinite(t)) v.fail("a tolerance > 0 in mm");
    plan.fine_tolerance_mm = t;
  });
  optional_key(session, "model", [&](const auto& v) {
    plan.model = v.as_string();
    if (plan.model != "offsets" && plan.model != "full") v.fail("offsets or full");
  });
  optional_key(session, "planner", [&](const auto& v) {
    plan.planner = v.as_string();
    if (plan.planner != "observability" && plan.planner != "spread") v.fail("observability or spread");
  });
  return plan;
}

}  // namespace pointcal::datasets
