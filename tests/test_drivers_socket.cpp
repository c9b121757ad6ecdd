// The socket layer over loopback: datagrams and lines arrive intact, every
// wait ends at its timeout, and a vanished peer is a connection error.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/drivers/socket.hpp"

namespace pointcal::drivers {
namespace {

using Clock = std::chrono::steady_clock;

TEST(Socket, UdpDatagramsArriveWithTheirSender) {
  UdpSocket a({"127.0.0.1", 0}, "a"), b({"127.0.0.1", 0}, "b");
  a.send_to(std::string("hello\0world", 11), b.local_endpoint());
  Endpoint from;
  const auto got = b.receive(Seconds(1.0), &from);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(*got, std::string("hello\0world", 11));
  EXPECT_EQ(from.port, a.local_endpoint().port);
}

TEST(Socket, UdpReceiveEndsAtItsTimeout) {
  UdpSocket a({"127.0.0.1", 0}, "a");
  const auto t0 = Clock::now();
  EXPECT_FALSE(a.receive(Seconds(0.05)).has_value());
  const double waited = Seconds(Clock::now() - t0).count();
  EXPECT_GE(waited, 0.045);
  EXPECT_LT(waited, 1.0);
}

TEST(Socket, TcpLinesAreFramedAcrossWritesAndCrLf) {
  TcpListener listener({"127.0.0.1", 0}, "server");
  TcpStream client = TcpStream::connect(listener.local_endpoint(), Seconds(1.0), "client");
  auto server = listener.accept(Seconds(1.0));
  ASSERT_TRUE(server.has_value());
  client.send("JOI");
  EXPECT_FALSE(server->read_line(Seconds(0.02)).has_value());  // incomplete line: no line yet
  client.send("NTS\r\nMOVE 1 2\nSTA");
  EXPECT_EQ(server->read_line(Seconds(1.0)).value(), "JOINTS");
  EXPECT_EQ(server->read_line(Seconds(1.0)).value(), "MOVE 1 2");
  EXPECT_FALSE(server->read_line(Seconds(0.02)).has_value());
}

TEST(Socket, ClosedPeerIsAConnectionError) {
  TcpListener listener({"127.0.0.1", 0}, "server");
  TcpStream client = TcpStream::connect(listener.local_endpoint(), Seconds(1.0), "client");
  { auto server = listener.accept(Seconds(1.0)); }  // accepted and closed at once
  try {
    client.read_line(Seconds(1.0));
    FAIL() << "no error";
  } catch (const DriverError& e) {
    EXPECT_EQ(e.kind(), DriverErrorKind::connection);
    EXPECT_NE(std::string(e.what()).find("client"), std::string::npos);
  }
}

TEST(Socket, ConnectToAClosedPortIsAConnectionError) {
  Endpoint unused;
  {
    TcpListener listener({"127.0.0.1", 0}, "tmp");
    unused = listener.local_endpoint();
  }
  EXPECT_THROW(TcpStream::connect(unused, Seconds(1.0), "client"), DriverError);
}

TEST(Socket, EndpointParsing) {
  const Endpoint e = Endpoint::parse("192.168.125.1:6510", "robot.address");
  EXPECT_EQ(e.host, "192.168.125.1");
  EXPECT_EQ(e.port, 6510);
  EXPECT_THROW(Endpoint::parse("localhost", "robot.address"), DriverError);
  EXPECT_THROW(Endpoint::parse("h:70000", "robot.address"), DriverError);
  EXPECT_THROW(Endpoint::parse("h:12x", "robot.address"), DriverError);
}

}  // namespace
}  // namespace pointcal::drivers
