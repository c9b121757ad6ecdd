#include "pointcal/drivers/socket.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

#include "pointcal/drivers/driver_error.hpp"

namespace pointcal::drivers {
namespace {

constexpr std::size_t kMaxLine = 64 * 1024;

[[noreturn]] void fail(DriverErrorKind kind, const std::string& label, const std::string& what) {
  throw DriverError(kind, label, what);
}

std::string errno_text() { return std::strerror(errno); }

sockaddr_in to_sockaddr(const Endpoint& e, const std::string& label) {
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(e.port);
  if (inet_pton(AF_INET, e.host.c_str(), &addr.sin_addr) == 1) return addr;
  addrinfo hints{};
  hints.ai_family = AF_INET;
  addrinfo* found = nullptr;
  if (getaddrinfo(e.host.c_str(), nullptr, &hints, &found) != 0 || found == nullptr) {
    fail(DriverErrorKind::connection, label, "cannot resolve host '" + e.host + "'");
  }
  addr.sin_addr = reinterpret_cast<sockaddr_in*>(found->ai_addr)->sin_addr;
  freeaddrinfo(found);
  return addr;
}

Endpoint from_sockaddr(const sockaddr_in& addr) {
  char text[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &addr.sin_addr, text, sizeof text);
  return Endpoint{text, ntohs(addr.sin_port)};
}

Endpoint bound_endpoint(int fd, const std::string& label) {
  sockaddr_in addr{};
  socklen_t len = sizeof addr;
  if (getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    fail(DriverErrorKind::connection, label, "getsockname: " + errno_text());
  }
  return from_sockaddr(addr);
}

// Milliseconds for poll(), rounded up so that a tiny positive timeout still waits.
int poll_ms(Seconds timeout) {
  if (!(timeout.count() > 0.0)) return 0;
  return static_cast<int>(std::min(std::ceil(timeout.count() * 1000.0), 3.6e6));
}

// Waits until `fd` is ready for `events` or `timeout` passes; retries on EINTR.
bool wait_ready(int fd, short events, Seconds timeout, const std::string& label) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::nanoseconds>(timeout);
  while (true) {
    pollfd p{fd, events, 0};
    const Seconds left = deadline - std::chrono::steady_clock::now();
    const int n = ::poll(&p, 1, poll_ms(left));
    if (n > 0) return true;
    if (n == 0) return false;
    if (errno != EINTR) fail(DriverErrorKind::connection, label, "poll: " + errno_text());
  }
}

void close_fd(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

}  // namespace

std::string Endpoint::to_string() const { return host + ":" + std::to_string(port); }

Endpoint Endpoint::parse(const std::string& text, const std::string& what) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) {
    fail(DriverErrorKind::refused, what, "expected host:port, got '" + text + "'");
  }
  unsigned port = 0;
  const char* begin = text.data() + colon + 1;
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(begin, end, port);
  if (r.ec != std::errc() || r.ptr != end || port > 65535) {
    fail(DriverErrorKind::refused, what, "port of '" + text + "' is not a number in 0..65535");
  }
  return Endpoint{text.substr(0, colon), static_cast<std::uint16_t>(port)};
}

// ---------------------------------------------------------------- UDP

UdpSocket::UdpSocket(const Endpoint& local, std::string label) : label_(std::move(label)) {
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) fail(DriverErrorKind::connection, label_, "socket: " + errno_text());
  const sockaddr_in addr = to_sockaddr(local, label_);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const std::string why = errno_text();
    close_fd(fd_);
    fail(DriverErrorKind::connection, label_, "cannot bind UDP " + local.to_string() + ": " + why);
  }
}

UdpSocket::~UdpSocket() { close_fd(fd_); }

UdpSocket::UdpSocket(UdpSocket&& other) noexcept : fd_(other.fd_), label_(std::move(other.label_)) { other.fd_ = -1; }

UdpSocket& UdpSocket::operator=(UdpSocket&& other) noexcept {
  if (this != &other) {
    close_fd(fd_);
    fd_ = other.fd_;
    label_ = std::move(other.label_);
    other.fd_ = -1;
  }
  return *this;
}

Endpoint UdpSocket::local_endpoint() const { return bound_endpoint(fd_, label_); }

void UdpSocket::send_to(const std::string& bytes, const Endpoint& to) {
  const sockaddr_in addr = to_sockaddr(to, label_);
  const ssize_t n = ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  if (n < 0 || static_cast<std::size_t>(n) != bytes.size()) {
    fail(DriverErrorKind::connection, label_, "sendto " + to.to_string() + ": " + errno_text());
  }
}

std::optional<std::string> UdpSocket::receive(Seconds timeout, Endpoint* from) {
  if (!wait_ready(fd_, POLLIN, timeout, label_)) return std::nullopt;
  std::string buffer(65536, '\0');
  sockaddr_in addr{};
  socklen_t len = sizeof addr;
  const ssize_t n = ::recvfrom(fd_, buffer.data(), buffer.size(), 0, reinterpret_cast<sockaddr*>(&addr), &len);
  if (n < 0) {
    // A previous datagram to a closed port reports ECONNREFUSED here on Linux: no data, not fatal.
    if (errno == ECONNREFUSED || errno == EAGAIN || errno == EINTR) return std::nullopt;
    fail(DriverErrorKind::connection, label_, "recvfrom: " + errno_text());
  }
  buffer.resize(static_cast<std::size_t>(n));
  if (from != nullptr) *from = from_sockaddr(addr);
  return buffer;
}

// ---------------------------------------------------------------- TCP stream

TcpStream::TcpStream(int fd, std::string label) : fd_(fd), label_(std::move(label)) {
  const int one = 1;
  ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
}

TcpStream TcpStream::connect(const Endpoint& to, Seconds timeout, std::string label) {
  const sockaddr_in addr = to_sockaddr(to, label);
  int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) fail(DriverErrorKind::connection, label, "socket: " + errno_text());
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    if (errno != EINPROGRESS) {
      const std::string why = errno_text();
      close_fd(fd);
      fail(DriverErrorKind::connection, label, "cannot connect to " + to.to_string() + ": " + why);
    }
    if (!wait_ready(fd, POLLOUT, timeout, label)) {
      close_fd(fd);
      fail(DriverErrorKind::timeout, label, "no TCP connection to " + to.to_string() + " within " +
                                                std::to_string(timeout.count()) + " s");
    }
    int error = 0;
    socklen_t len = sizeof error;
    ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &len);
    if (error != 0) {
      close_fd(fd);
      fail(DriverErrorKind::connection, label, "cannot connect to " + to.to_string() + ": " + std::strerror(error));
    }
  }
  // Back to blocking: reads and writes are bounded by poll() instead.
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  return TcpStream(fd, std::move(label));
}

TcpStream::~TcpStream() { close(); }

TcpStream::TcpStream(TcpStream&& other) noexcept
    : fd_(other.fd_), label_(std::move(other.label_)), buffer_(std::move(other.buffer_)) {
  other.fd_ = -1;
}

TcpStream& TcpStream::operator=(TcpStream&& other) noexcept {
  if (this != &other) {
    close();
    fd_ = other.fd_;
    label_ = std::move(other.label_);
    buffer_ = std::move(other.buffer_);
    other.fd_ = -1;
  }
  return *this;
}

void TcpStream::close() { close_fd(fd_); }

void TcpStream::send(const std::string& bytes) {
  if (fd_ < 0) fail(DriverErrorKind::connection, label_, "connection is closed");
  std::size_t sent = 0;
  while (sent < bytes.size()) {
    // MSG_NOSIGNAL: a peer that has gone away is an error here, not SIGPIPE.
    const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string why = errno_text();
      close();
      fail(DriverErrorKind::connection, label_, "connection lost while sending: " + why);
    }
    sent += static_cast<std::size_t>(n);
  }
}

std::optional<std::string> TcpStream::read_line(Seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::nanoseconds>(timeout);
  while (true) {
    const auto newline = buffer_.find('\n');
    if (newline != std::string::npos) {
      std::string line = buffer_.substr(0, newline);
      buffer_.erase(0, newline + 1);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      return line;
    }
    if (buffer_.size() > kMaxLine) fail(DriverErrorKind::protocol, label_, "line longer than 64 KiB");
    if (fd_ < 0) fail(DriverErrorKind::connection, label_, "connection is closed");
    const Seconds left = deadline - std::chrono::steady_clock::now();
    if (!wait_ready(fd_, POLLIN, left, label_)) return std::nullopt;
    char chunk[4096];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n == 0) {
      close();
      fail(DriverErrorKind::connection, label_, "connection closed by the peer");
    }
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string why = errno_text();
      close();
      fail(DriverErrorKind::connection, label_, "connection lost: " + why);
    }
    buffer_.append(chunk, static_cast<std::size_t>(n));
  }
}

// ---------------------------------------------------------------- TCP listener

TcpListener::TcpListener(const Endpoint& local, std::string label) : label_(std::move(label)) {
  fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) fail(DriverErrorKind::connection, label_, "socket: " + errno_text());
  const int one = 1;
  ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  const sockaddr_in addr = to_sockaddr(local, label_);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd_, 4) != 0) {
    const std::string why = errno_text();
    close_fd(fd_);
    fail(DriverErrorKind::connection, label_, "cannot listen on TCP " + local.to_string() + ": " + why);
  }
}

TcpListener::~TcpListener() { close_fd(fd_); }

Endpoint TcpListener::local_endpoint() const { return bound_endpoint(fd_, label_); }

std::optional<TcpStream> TcpListener::accept(Seconds timeout) {
  if (!wait_ready(fd_, POLLIN, timeout, label_)) return std::nullopt;
  const int fd = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
  if (fd < 0) {
    if (errno == EINTR || errno == EAGAIN || errno == ECONNABORTED) return std::nullopt;
    fail(DriverErrorKind::connection, label_, "accept: " + errno_text());
  }
  return TcpStream(fd, label_);
}

}  // namespace pointcal::drivers
