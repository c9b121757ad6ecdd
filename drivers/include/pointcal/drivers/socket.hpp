#pragma once
/// Thin RAII wrappers over POSIX UDP and TCP sockets (IPv4), where every
/// blocking call takes a timeout: a driver or a test never hangs on the
/// network. Failures throw DriverError naming the socket's label.

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

namespace pointcal::drivers {

using Seconds = std::chrono::duration<double>;

/// An IPv4 address and port. Text form "host:port"; host is a dotted quad or
/// a name resolved once (e.g. "localhost").
struct Endpoint {
  std::string host = "127.0.0.1";
  std::uint16_t port = 0;

  std::string to_string() const;
  /// Parses "host:port"; throws DriverError(refused) naming `what` for bad text.
  static Endpoint parse(const std::string& text, const std::string& what);
};

/// A UDP socket bound to a local endpoint (port 0: any free port).
class UdpSocket {
 public:
  UdpSocket(const Endpoint& local, std::string label);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;
  UdpSocket(UdpSocket&& other) noexcept;
  UdpSocket& operator=(UdpSocket&& other) noexcept;

  /// The bound endpoint (the real port when bound to port 0).
  Endpoint local_endpoint() const;
  void send_to(const std::string& bytes, const Endpoint& to);
  /// One datagram, or nullopt when none arrives within `timeout`. `from`
  /// receives the sender when given.
  std::optional<std::string> receive(Seconds timeout, Endpoint* from = nullptr);

 private:
  int fd_ = -1;
  std::string label_;
};

/// A connected TCP stream with newline-framed reads.
class TcpStream {
 public:
  /// Connects within `timeout`; throws DriverError(connection / timeout).
  static TcpStream connect(const Endpoint& to, Seconds timeout, std::string label);
  TcpStream(int fd, std::string label);
  ~TcpStream();
  TcpStream(const TcpStream&) = delete;
  TcpStream& operator=(const TcpStream&) = delete;
  TcpStream(TcpStream&& other) noexcept;
  TcpStream& operator=(TcpStream&& other) noexcept;

  /// Sends all bytes (or throws DriverError(connection) when the peer is gone).
  void send(const std::string& bytes);
  /// The next line without its "\n" (a trailing "\r" is dropped too), or
  /// nullopt when none completes within `timeout`. A closed connection throws
  /// DriverError(connection); a line longer than 64 KiB DriverError(protocol).
  std::optional<std::string> read_line(Seconds timeout);
  bool is_open() const { return fd_ >= 0; }
  void close();

 private:
  int fd_ = -1;
  std::string label_;
  std::string buffer_;
};

/// A listening TCP socket.
class TcpListener {
 public:
  TcpListener(const Endpoint& local, std::string label);
  ~TcpListener();
  TcpListener(const TcpListener&) = delete;
  TcpListener& operator=(const TcpListener&) = delete;

  Endpoint local_endpoint() const;
  /// A new connection, or nullopt when none arrives within `timeout`.
  std::optional<TcpStream> accept(Seconds timeout);

 private:
  int fd_ = -1;
  std::string label_;
};

}  // namespace pointcal::drivers
