#include "pointcal/drivers/egm_messages.hpp"

#include <cmath>

#include "egm.pb.h"
#include "pointcal/drivers/driver_error.hpp"

namespace pointcal::drivers::egm {
namespace {

void set_joints(abb::egm::EgmJoints* out, const std::vector<double>& joints_deg) {
  for (double q : joints_deg) out->add_joints(q);
}

std::vector<double> get_joints(const abb::egm::EgmJoints& in, const std::string& device, const char* what) {
  std::vector<double> q(in.joints().begin(), in.joints().end());
  for (std::size_t i = 0; i < q.size(); ++i) {
    if (!std::isfinite(q[i])) {
      throw DriverError(DriverErrorKind::protocol, device,
                        std::string(what) + " joint " + std::to_string(i + 1) + " is not a finite number");
    }
  }
  return q;
}

std::string serialize(const google::protobuf::MessageLite& m) {
  std::string bytes;
  m.SerializeToString(&bytes);
  return bytes;
}

}  // namespace

const char* to_string(MotorState s) {
  switch (s) {
    case MotorState::on: return "MOTORS_ON";
    case MotorState::off: return "MOTORS_OFF";
    default: return "MOTORS_UNDEFINED";
  }
}

const char* to_string(MciState s) {
  switch (s) {
    case MciState::error: return "MCI_ERROR";
    case MciState::stopped: return "MCI_STOPPED";
    case MciState::running: return "MCI_RUNNING";
    default: return "MCI_UNDEFINED";
  }
}

const char* to_string(RapidState s) {
  switch (s) {
    case RapidState::stopped: return "RAPID_STOPPED";
    case RapidState::running: return "RAPID_RUNNING";
    default: return "RAPID_UNDEFINED";
  }
}

std::string encode(const SensorMessage& message) {
  abb::egm::EgmSensor m;
  auto* header = m.mutable_header();
  header->set_seqno(message.seqno);
  header->set_tm(message.time_ms);
  header->set_mtype(abb::egm::EgmHeader::MSGTYPE_CORRECTION);
  set_joints(m.mutable_planned()->mutable_joints(), message.planned_joints_deg);
  return serialize(m);
}

std::string encode(const RobotMessage& message) {
  abb::egm::EgmRobot m;
  auto* header = m.mutable_header();
  header->set_seqno(message.seqno);
  header->set_tm(message.time_ms);
  header->set_mtype(abb::egm::EgmHeader::MSGTYPE_DATA);
  set_joints(m.mutable_feedback()->mutable_joints(), message.feedback_joints_deg);
  set_joints(m.mutable_planned()->mutable_joints(), message.planned_joints_deg);
  m.mutable_motorstate()->set_state(static_cast<abb::egm::EgmMotorState::MotorStateType>(message.motors));
  m.mutable_mcistate()->set_state(static_cast<abb::egm::EgmMCIState::MCIStateType>(message.mci));
  m.set_mciconvergencemet(message.convergence_met);
  m.mutable_rapidexecstate()->set_state(
      static_cast<abb::egm::EgmRapidCtrlExecState::RapidCtrlExecStateType>(message.rapid));
  return serialize(m);
}

RobotMessage decode_robot(const std::string& bytes, const std::string& device) {
  abb::egm::EgmRobot m;
  // ParsePartial: an absent `required` enum inside a state message is the
  // controller's business; we read what is there and judge the states below.
  if (!m.ParsePartialFromString(bytes)) {
    throw DriverError(DriverErrorKind::protocol, device,
                      "a datagram of " + std::to_string(bytes.size()) + " bytes is not an EgmRobot message");
  }
  if (!m.has_header() || m.header().mtype() != abb::egm::EgmHeader::MSGTYPE_DATA) {
    throw DriverError(DriverErrorKind::protocol, device, "EgmRobot message without a header of type MSGTYPE_DATA");
  }
  if (!m.has_feedback() || !m.feedback().has_joints() || m.feedback().joints().joints_size() == 0) {
    throw DriverError(DriverErrorKind::protocol, device,
                      "EgmRobot message without feedback joints (is the EGM set up for joint mode?)");
  }
  RobotMessage out;
  out.seqno = m.header().seqno();
  out.time_ms = m.header().tm();
  out.feedback_joints_deg = get_joints(m.feedback().joints(), device, "feedback");
  if (m.has_planned() && m.planned().has_joints()) {
    out.planned_joints_deg = get_joints(m.planned().joints(), device, "planned");
  }
  if (m.has_motorstate()) out.motors = static_cast<MotorState>(m.motorstate().state());
  if (m.has_mcistate()) out.mci = static_cast<MciState>(m.mcistate().state());
  if (m.has_rapidexecstate()) out.rapid = static_cast<RapidState>(m.rapidexecstate().state());
  out.convergence_met = m.mciconvergencemet();
  return out;
}

SensorMessage decode_sensor(const std::string& bytes, const std::string& device) {
  abb::egm::EgmSensor m;
  if (!m.ParsePartialFromString(bytes)) {
    throw DriverError(DriverErrorKind::protocol, device,
                      "a datagram of " + std::to_string(bytes.size()) + " bytes is not an EgmSensor message");
  }
  if (!m.has_header() || m.header().mtype() != abb::egm::EgmHeader::MSGTYPE_CORRECTION) {
    throw DriverError(DriverErrorKind::protocol, device, "EgmSensor message without a header of type MSGTYPE_CORRECTION");
  }
  SensorMessage out;
  out.seqno = m.header().seqno();
  out.time_ms = m.header().tm();
  if (m.has_planned() && m.planned().has_joints()) {
    out.planned_joints_deg = get_joints(m.planned().joints(), device, "planned");
  }
  return out;
}

}  // namespace pointcal::drivers::egm
