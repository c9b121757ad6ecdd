// The EGM messages against hand-built protobuf wire bytes of ABB's published
// layout (egm.proto field numbers and types): an independent check of the
// generated code and of our use of it. Bytes are written out by hand from the
// protobuf encoding rules: tag = (field << 3) | wire type, varints base 128
// little-endian, doubles as fixed64 little-endian IEEE 754, nested messages
// length-delimited, proto2 repeated doubles unpacked (one tag per value).
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/drivers/egm_messages.hpp"

namespace pointcal::drivers {
namespace {

std::string bytes(std::initializer_list<int> values) {
  std::string out;
  for (int v : values) out.push_back(static_cast<char>(static_cast<std::uint8_t>(v)));
  return out;
}

std::string hex(const std::string& s) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (unsigned char c : s) {
    out += digits[c >> 4];
    out += digits[c & 15];
    out += ' ';
  }
  return out;
}

TEST(EgmMessages, SensorMessageEncodesToPublishedLayoutByteForByte) {
  egm::SensorMessage m;
  m.seqno = 7;
  m.time_ms = 1000;
  m.planned_joints_deg = {10.0, -20.5};
  const std::string expected = bytes({
      0x0a, 0x07,                    // field 1 header, length 7
      0x08, 0x07,                    //   seqno = 7
      0x10, 0xe8, 0x07,              //   tm = 1000 (varint 0xe8 0x07)
      0x18, 0x03,                    //   mtype = MSGTYPE_CORRECTION
      0x12, 0x14,                    // field 2 planned, length 20
      0x0a, 0x12,                    //   field 1 joints, length 18
      0x09, 0, 0, 0, 0, 0, 0, 0x24, 0x40,        // joints = 10.0   (0x4024000000000000)
      0x09, 0, 0, 0, 0, 0, 0x80, 0x34, 0xc0,     // joints = -20.5  (0xc034800000000000)
  });
  const std::string actual = egm::encode(m);
  EXPECT_EQ(hex(actual), hex(expected));
}

// EgmRobot as a controller in joint mode sends it.
const std::string kRobotBytes = bytes({
    0x0a, 0x06, 0x08, 0x03, 0x10, 0x28, 0x18, 0x02,  // header: seqno 3, tm 40, MSGTYPE_DATA
    0x12, 0x14, 0x0a, 0x12,                          // feedBack { joints {
    0x09, 0, 0, 0, 0, 0, 0x80, 0x56, 0x40,           //   90.0
    0x09, 0, 0, 0, 0, 0, 0x80, 0x46, 0xc0,           //   -45.0 } }
    0x1a, 0x0b, 0x0a, 0x09,                          // planned { joints {
    0x09, 0, 0, 0, 0, 0, 0, 0xd0, 0x3f,              //   0.25 } }
    0x22, 0x02, 0x08, 0x01,                          // motorState MOTORS_ON
    0x2a, 0x02, 0x08, 0x03,                          // mciState MCI_RUNNING
    0x30, 0x01,                                      // mciConvergenceMet true
    0x42, 0x02, 0x08, 0x02,                          // rapidExecState RAPID_RUNNING
});

TEST(EgmMessages, RobotMessageDecodesFromHandBuiltBytes) {
  const egm::RobotMessage m = egm::decode_robot(kRobotBytes, "test");
  EXPECT_EQ(m.seqno, 3u);
  EXPECT_EQ(m.time_ms, 40u);
  ASSERT_EQ(m.feedback_joints_deg.size(), 2u);
  EXPECT_EQ(m.feedback_joints_deg[0], 90.0);
  EXPECT_EQ(m.feedback_joints_deg[1], -45.0);
  ASSERT_EQ(m.planned_joints_deg.size(), 1u);
  EXPECT_EQ(m.planned_joints_deg[0], 0.25);
  EXPECT_EQ(m.motors, egm::MotorState::on);
  EXPECT_EQ(m.mci, egm::MciState::running);
  EXPECT_EQ(m.rapid, egm::RapidState::running);
  EXPECT_TRUE(m.convergence_met);
}

TEST(EgmMessages, RobotMessageEncodesToTheSameBytes) {
  egm::RobotMessage m;
  m.seqno = 3;
  m.time_ms = 40;
  m.feedback_joints_deg = {90.0, -45.0};
  m.planned_joints_deg = {0.25};
  m.motors = egm::MotorState::on;
  m.mci = egm::MciState::running;
  m.rapid = egm::RapidState::running;
  m.convergence_met = true;
  EXPECT_EQ(hex(egm::encode(m)), hex(kRobotBytes));
}

TEST(EgmMessages, FieldsWeDoNotUseAndPackedJointsStillParse) {
  // A newer controller adds utilizationRate (field 10, fixed64) and test
  // signals (field 7); a proto3 peer may pack the repeated joints (one
  // length-delimited run of doubles). Both are valid wire forms of the layout.
  const std::string message = bytes({
      0x0a, 0x02, 0x18, 0x02,                              // header: MSGTYPE_DATA only
      0x12, 0x14, 0x0a, 0x12,                              // feedBack { joints {
      0x0a, 0x10,                                          //   joints packed: one run of 16 bytes
      0, 0, 0, 0, 0, 0, 0x24, 0x40,                        //   10.0
      0, 0, 0, 0, 0, 0, 0xd0, 0x3f,                        //   0.25 } }
      0x22, 0x02, 0x08, 0x02,                              // motorState MOTORS_OFF
      0x3a, 0x09, 0x09, 0, 0, 0, 0, 0, 0, 0xf0, 0x3f,      // testSignals { 1.0 }
      0x51, 0, 0, 0, 0, 0, 0, 0xe0, 0x3f,                  // utilizationRate 0.5
  });
  const egm::RobotMessage m = egm::decode_robot(message, "test");
  ASSERT_EQ(m.feedback_joints_deg.size(), 2u);
  EXPECT_EQ(m.feedback_joints_deg[0], 10.0);
  EXPECT_EQ(m.feedback_joints_deg[1], 0.25);
  EXPECT_EQ(m.motors, egm::MotorState::off);
  EXPECT_EQ(m.mci, egm::MciState::undefined);  // absent
  EXPECT_FALSE(m.convergence_met);
}

TEST(EgmMessages, SensorMessageRoundTripsThroughTheControllerSideDecoder) {
  egm::SensorMessage m;
  m.seqno = 4000000000u;  // five-byte varint
  m.time_ms = 0;
  m.planned_joints_deg = {1e-300, -0.0, 123.456};
  const egm::SensorMessage back = egm::decode_sensor(egm::encode(m), "test");
  EXPECT_EQ(back.seqno, m.seqno);
  EXPECT_EQ(back.planned_joints_deg, m.planned_joints_deg);
}

void expect_protocol_error(const std::function<void()>& f, const std::string& fragment) {
  try {
    f();
    ADD_FAILURE() << "no error";
  } catch (const DriverError& e) {
    EXPECT_EQ(e.kind(), DriverErrorKind::protocol);
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("robot-x"), std::string::npos) << e.what();
  }
}

TEST(EgmMessages, BadMessagesAreProtocolErrorsNamingTheDevice) {
  expect_protocol_error([] { egm::decode_robot(bytes({0xff, 0xff, 0xff}), "robot-x"); }, "not an EgmRobot");
  // A sensor message arriving where a robot message is expected: wrong type.
  egm::SensorMessage s;
  s.planned_joints_deg = {1.0};
  expect_protocol_error([&] { egm::decode_robot(egm::encode(s), "robot-x"); }, "MSGTYPE_DATA");
  // Header only: no feedback joints (EGM in pose mode).
  expect_protocol_error([] { egm::decode_robot(bytes({0x0a, 0x02, 0x18, 0x02}), "robot-x"); }, "feedback joints");
  // A NaN joint (0x7ff8000000000000).
  expect_protocol_error(
      [] {
        egm::decode_robot(bytes({0x0a, 0x02, 0x18, 0x02, 0x12, 0x0b, 0x0a, 0x09, 0x09, 0, 0, 0, 0, 0, 0, 0xf8, 0x7f}),
                          "robot-x");
      },
      "not a finite number");
}

}  // namespace
}  // namespace pointcal::drivers
