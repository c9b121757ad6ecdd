#pragma once
/// The joint-space subset of ABB's EGM messages (drivers/proto/egm.proto,
/// ABB's published layout) as plain structs, with their protobuf encoding.
/// Units are the wire's: joints in DEGREES, time stamps in ms. The drivers
/// convert to rad at their boundary.

#include <cstdint>
#include <string>
#include <vector>

namespace pointcal::drivers::egm {

enum class MotorState { undefined = 0, on = 1, off = 2 };
enum class MciState { undefined = 0, error = 1, stopped = 2, running = 3 };  ///< the EGM (motion correction) state
enum class RapidState { undefined = 0, stopped = 1, running = 2 };

const char* to_string(MotorState s);
const char* to_string(MciState s);
const char* to_string(RapidState s);

/// EgmRobot: controller -> sensor, once per EGM cycle (header mtype DATA).
struct RobotMessage {
  std::uint32_t seqno = 0;
  std::uint32_t time_ms = 0;
  std::vector<double> feedback_joints_deg;  ///< measured joint positions
  std::vector<double> planned_joints_deg;   ///< the controller's current reference
  MotorState motors = MotorState::undefined;
  MciState mci = MciState::undefined;
  RapidState rapid = RapidState::undefined;
  bool convergence_met = false;             ///< mciConvergenceMet
};

/// EgmSensor: sensor -> controller, position guidance (header mtype CORRECTION).
struct SensorMessage {
  std::uint32_t seqno = 0;
  std::uint32_t time_ms = 0;
  std::vector<double> planned_joints_deg;  ///< the joint reference
};

/// Protobuf wire bytes of an EgmSensor (header, planned.joints).
std::string encode(const SensorMessage& message);
/// Protobuf wire bytes of an EgmRobot (header, feedBack.joints, planned.joints,
/// motorState, mciState, mciConvergenceMet, rapidExecState).
std::string encode(const RobotMessage& message);

/// Parses an EgmRobot. Throws DriverError(protocol) naming `device` for bytes
/// that are not an EgmRobot, a header whose type is not DATA, no feedback
/// joints, or non-finite joint values.
RobotMessage decode_robot(const std::string& bytes, const std::string& device);
/// Parses an EgmSensor. Throws DriverError(protocol) for bytes that are not an
/// EgmSensor, a type other than CORRECTION, or non-finite joint values.
SensorMessage decode_sensor(const std::string& bytes, const std::string& device);

}  // namespace pointcal::drivers::egm
