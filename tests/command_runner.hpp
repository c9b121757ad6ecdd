#pragma once
// Runs the built `pointcal` binary as a child process (fork/exec, no shell):
// its exit status or the signal that ended it, its standard output and
// error, and a kill after a timeout, so a test of a command line can tell
// a clean error exit from a crash or a hang.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <string>
#include <vector>

namespace pointcal::test {

inline const std::string& pointcal_binary() {
  static const std::string path = std::string(POINTCAL_BINARY_DIR) + "/app/pointcal";
  return path;
}

struct CommandOutcome {
  bool exited = false;     ///< ended by exit(); false: killed by a signal, or not started
  int status = -1;         ///< exit status when exited
  int signal = 0;          ///< the signal that ended it, when not exited
  bool timed_out = false;  ///< killed by us after the timeout
  std::string out, err;

  /// Lines of standard error (a last line without '\n' counts too).
  int error_lines() const {
    const auto n = static_cast<int>(std::count(err.begin(), err.end(), '\n'));
    return n + (!err.empty() && err.back() != '\n' ? 1 : 0);
  }
};

/// Runs `binary args...` with standard input from /dev/null; kills it
/// (SIGKILL) after `timeout_s` seconds.
inline CommandOutcome run_command(const std::string& binary, const std::vector<std::string>& args,
                                  double timeout_s = 60.0) {
  CommandOutcome result;
  int out_pipe[2], err_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) return result;
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) {
    ::close(out_pipe[0]);
    ::close(out_pipe[1]);
    return result;
  }
  std::vector<std::string> argv_strings{binary};
  argv_strings.insert(argv_strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : argv_strings) argv.push_back(s.data());
  argv.push_back(nullptr);

  const pid_t pid = ::fork();
  if (pid == 0) {
    const int null_in = ::open("/dev/null", O_RDONLY);
    if (null_in >= 0) ::dup2(null_in, 0);
    ::dup2(out_pipe[1], 1);
    ::dup2(err_pipe[1], 2);
    ::execv(binary.c_str(), argv.data());
    ::_exit(127);
  }
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  if (pid < 0) {
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    return result;
  }

  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&result.out, &result.err};
  int open_fds = 2;
  while (open_fds > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      result.timed_out = true;
      ::kill(pid, SIGKILL);
      break;
    }
    const int ready = ::poll(fds, 2, static_cast<int>(left.count()));
    if (ready < 0 && errno != EINTR) break;
    for (int k = 0; k < 2; ++k) {
      if (fds[k].fd < 0 || !(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      char buffer[4096];
      const ssize_t n = ::read(fds[k].fd, buffer, sizeof buffer);
      if (n > 0) {
        sinks[k]->append(buffer, static_cast<std::size_t>(n));
      } else if (n == 0 || errno != EINTR) {
        ::close(fds[k].fd);
        fds[k].fd = -1;
        --open_fds;
      }
    }
  }
  for (const pollfd& p : fds)
    if (p.fd >= 0) ::close(p.fd);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status)) {
    result.exited = true;
    result.status = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    result.signal = WTERMSIG(status);
  }
  return result;
}

/// The built pointcal binary with `args`.
inline CommandOutcome run_pointcal(const std::vector<std::string>& args, double timeout_s = 60.0) {
  return run_command(pointcal_binary(), args, timeout_s);
}

}  // namespace pointcal::test
