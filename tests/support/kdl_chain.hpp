#pragma once
// A pointcal RobotModel rebuilt as an orocos KDL chain, segment by segment
// from KDL's own DH frames: the second implementation the kinematics tests
// and benchmarks compare against. Only with POINTCAL_HAVE_KDL.
#ifdef POINTCAL_HAVE_KDL
#include <kdl/chain.hpp>
#include <kdl/frames.hpp>

#include "pointcal/kinematics/robot_model.hpp"

namespace pointcal::test {

inline KDL::Frame to_kdl(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d& R = T.linear();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)),
                    KDL::Vector(T.translation().x(), T.translation().y(), T.translation().z()));
}

/// base frame, one segment per joint (two for modified DH), flange frame.
/// General chains: theta_offset enters the origin (it turns about the joint axis).
inline KDL::Chain to_kdl_chain(const kinematics::RobotModel& model) {
  KDL::Chain chain;
  chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::Fixed), to_kdl(model.T_base_link0)));
  for (const kinematics::JointDh& j : model.joints) {
    if (model.convention == kinematics::DhConvention::general) {
      // As kdl_parser builds a URDF joint: a rotation about the axis line
      // through the origin (axis in the parent frame), then the origin frame.
      Eigen::Isometry3d T_origin = Eigen::Isometry3d::Identity();
      T_origin.linear() = j.origin_rotation;
      T_origin.translation() = j.origin_translation_mm;
      const KDL::Frame origin = to_kdl(T_origin) * KDL::Frame(KDL::Rotation::Rot2(KDL::Vector(j.axis.x(), j.axis.y(), j.axis.z()), j.theta_offset_rad));
      const Eigen::Vector3d axis_parent = j.origin_rotation * j.axis;
      chain.addSegment(KDL::Segment(KDL::Joint("j", origin.p, KDL::Vector(axis_parent.x(), axis_parent.y(), axis_parent.z()),
                                               KDL::Joint::RotAxis),
                                    origin));
    } else if (model.convention == kinematics::DhConvention::standard) {
      // KDL segment: joint rotation Rz(q), then DH(a, alpha, d, offset) = Rz(offset) Tz(d) Tx(a) Rx(alpha).
      chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), KDL::Frame::DH(j.a_mm, j.alpha_rad, j.d_mm, j.theta_offset_rad)));
    } else {
      // Craig: Rx(alpha) Tx(a) Rz(offset) Tz(d), then Rz(q) (it commutes with Tz(d)).
      chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::Fixed),
                                    KDL::Frame::DH_Craig1989(j.a_mm, j.alpha_rad, j.d_mm, j.theta_offset_rad)));
      chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), KDL::Frame::Identity()));
    }
  }
  chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::Fixed), to_kdl(model.T_linkN_flange)));
  return chain;
}

}  // namespace pointcal::test
#endif
