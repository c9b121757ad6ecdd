// The PSD box stream over loopback UDP and TCP: readings pass through
// exactly, read() waits for samples taken after it was called, and a silent
// box, a frozen box and a PSD the fixture lacks are each a clear error.
#include <gtest/gtest.h>

#include <chrono>
#include <mutex>
#include <thread>

#include "drivers_peers.hpp"
#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/drivers/peers/psd_box_server.hpp"
#include "pointcal/drivers/psd_box.hpp"

namespace pointcal::drivers {
namespace {

class PsdBoxTest : public ::testing::TestWithParam<Transport> {};

struct Box {
  test::CountingPsds psds;
  std::mutex mutex;
  std::unique_ptr<peers::PsdBoxServer> server;
  explicit Box(Transport t, servo::Laser* laser = nullptr) {
    peers::PsdBoxServerOptions o;
    o.transport = t;
    o.rate_hz = 200;
    o.device_mutex = &mutex;
    server = std::make_unique<peers::PsdBoxServer>(psds, laser, o);
  }
  PsdBoxOptions client_options(Transport t) const {
    PsdBoxOptions o;
    o.transport = t;
    o.box = server->local_endpoint();
    o.local = {"127.0.0.1", 0};
    o.timeout_s = 0.5;
    o.stale_after_s = 0.1;
    return o;
  }
  int reads() {
    std::lock_guard lock(mutex);
    return psds.reads;
  }
};

void expect_error(const std::function<void()>& f, DriverErrorKind kind, const std::string& fragment) {
  test::expect_driver_error(f, kind, "PSD box", fragment);
}

TEST_P(PsdBoxTest, ReadingsArriveExactlyAndAfterTheRequest) {
  Box box(GetParam());
  PsdBox client({"PSD1", "PSD2"}, box.client_options(GetParam()));
  for (int trial = 0; trial < 3; ++trial) {
    const int reads_before = box.reads();
    const auto r = client.read();
    ASSERT_TRUE(r.at("PSD1").has_value());
    // The sample is the k-th the box took, with k after the request: x = 0.001 k exactly as sent.
    const double k = r.at("PSD1")->x_mm / 0.001;
    const int sample = static_cast<int>(std::lround(k));
    EXPECT_GT(sample, reads_before);
    EXPECT_EQ(r.at("PSD1")->x_mm, 0.001 * sample);
    EXPECT_EQ(r.at("PSD1")->y_mm, -0.002 * sample);
    EXPECT_EQ(r.at("PSD1")->intensity, 0.5);
    // PSD2 of the same frame: lit on even samples, dark on odd ones.
    EXPECT_EQ(r.at("PSD2").has_value(), sample % 2 == 0);
  }
}

TEST_P(PsdBoxTest, SilentBoxIsATimeout) {
  Box box(GetParam());
  PsdBox client({"PSD1", "PSD2"}, box.client_options(GetParam()));
  client.read();
  box.server->set_silent(true);
  expect_error([&] { client.read(); }, DriverErrorKind::timeout, "for ");
}

TEST_P(PsdBoxTest, FrozenBoxIsStaleData) {
  Box box(GetParam());
  PsdBox client({"PSD1", "PSD2"}, box.client_options(GetParam()));
  client.read();
  box.server->set_frozen(true);
  expect_error([&] { client.read(); }, DriverErrorKind::stale_data, "time stamp has stayed");
}

TEST_P(PsdBoxTest, PsdTheFixtureLacksIsAProtocolError) {
  Box box(GetParam());
  PsdBox client({"PSD1"}, box.client_options(GetParam()));
  expect_error([&] { client.read(); }, DriverErrorKind::protocol, "'PSD2', which the fixture does not have");
}

TEST_P(PsdBoxTest, PsdTheBoxNeverSendsIsATimeoutNamingIt) {
  Box box(GetParam());
  PsdBox client({"PSD1", "PSD2", "PSD3"}, box.client_options(GetParam()));
  // PSD3 is unknown to the box: the client waits for it and names it.
  try {
    client.read();
    FAIL();
  } catch (const DriverError& e) {
    EXPECT_NE(std::string(e.what()).find("PSD3"), std::string::npos) << e.what();
  }
}

TEST_P(PsdBoxTest, BoxSwitchesTheLaserAndReportsIt) {
  auto world = test::default_world();
  Box box(GetParam(), &world->laser());
  PsdBox client({"PSD1", "PSD2"}, box.client_options(GetParam()));
  PsdBoxLaser laser(client);
  laser.set_on(true);
  EXPECT_TRUE(laser.is_on());
  {
    std::lock_guard lock(box.mutex);
    EXPECT_TRUE(world->laser().is_on());
  }
  laser.set_on(false);
  EXPECT_FALSE(laser.is_on());
}

INSTANTIATE_TEST_SUITE_P(Transports, PsdBoxTest, ::testing::Values(Transport::udp, Transport::tcp),
                         [](const auto& info) { return info.param == Transport::udp ? "udp" : "tcp"; });

TEST(PsdBox, SimulatedFixtureThroughTheBoxMatchesItsIdealReadingsWithinNoise) {
  auto world = test::default_world();
  std::mutex mutex;
  peers::PsdBoxServerOptions o;
  o.device_mutex = &mutex;
  peers::PsdBoxServer server(world->psds(), &world->laser(), o);
  PsdBoxOptions c;
  c.box = server.local_endpoint();
  c.local = {"127.0.0.1", 0};
  PsdBox client({"PSD1", "PSD2"}, c);
  PsdBoxLaser laser(client);
  laser.set_on(true);
  const auto r = client.read();
  std::lock_guard lock(mutex);
  const auto ideal = world->ideal_psd_readings();
  for (const auto& [id, reading] : ideal) {
    ASSERT_EQ(reading.has_value(), r.at(id).has_value()) << id;
    if (reading) {
      EXPECT_NEAR(r.at(id)->x_mm, reading->x_mm, 5 * world->options().psd_noise_mm + 0.001);
      EXPECT_NEAR(r.at(id)->y_mm, reading->y_mm, 5 * world->options().psd_noise_mm + 0.001);
    }
  }
}

}  // namespace
}  // namespace pointcal::drivers
