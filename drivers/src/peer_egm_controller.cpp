#include "pointcal/drivers/peers/egm_controller_peer.hpp"

#include <chrono>
#include <cmath>
#include <optional>

#include "pointcal/drivers/driver_error.hpp"

namespace pointcal::drivers::peers {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kRadPerDeg = M_PI / 180.0;

std::vector<double> to_deg(const Eigen::VectorXd& rad) {
  std::vector<double> deg(static_cast<std::size_t>(rad.size()));
  for (Eigen::Index i = 0; i < rad.size(); ++i) deg[static_cast<std::size_t>(i)] = rad[i] / kRadPerDeg;
  return deg;
}

// Calls `f` with the shared arm mutex held, when there is one.
template <typename F>
auto with_arm_lock(std::mutex* arm_mutex, F&& f) {
  if (arm_mutex) {
    std::lock_guard lock(*arm_mutex);
    return f();
  }
  return f();
}

// The controller's motion model between cycles (radians).
struct Motion {
  Eigen::VectorXd feedback, commanded, reference, settled_at;
  int steady_cycles = 0;
};

// Receives until `next`, taking every sensor reference into `latest` (the last one wins); true when one arrived.
bool receive_references(UdpSocket& socket, Clock::time_point next, const Eigen::VectorXd& reference,
                        Eigen::VectorXd& latest, std::atomic<int>& references) {
  bool received = false;
  while (true) {
    const Seconds left = next - Clock::now();
    std::optional<std::string> datagram;
    try {
      datagram = socket.receive(left.count() > 0 ? left : Seconds(0));
    } catch (const DriverError&) {
      datagram.reset();
    }
    if (!datagram) break;
    try {
      const egm::SensorMessage m = egm::decode_sensor(*datagram, "EGM controller peer");
      if (static_cast<Eigen::Index>(m.planned_joints_deg.size()) == reference.size()) {
        for (Eigen::Index i = 0; i < latest.size(); ++i)
          latest[i] = m.planned_joints_deg[static_cast<std::size_t>(i)] * kRadPerDeg;
        ++references;
        received = true;
      }
    } catch (const DriverError&) {
      // A real controller ignores a bad datagram too.
    }
    if (left.count() <= 0) break;
  }
  return received;
}

// Takes `latest` as the reference (counting steady cycles) and ramps the commanded position toward it one cycle.
void ramp_toward(Motion& motion, const Eigen::VectorXd& latest, bool received,
                 const EgmControllerPeerOptions& options) {
  // Steady means the sensor keeps sending the same reference: a cycle in
  // which nothing arrived (the sensor's thread delayed on a loaded
  // machine) neither counts nor resets, or the arm would settle at a
  // point part-way along the ramp.
  if (latest != motion.reference) {
    motion.steady_cycles = 0;
  } else if (received) {
    ++motion.steady_cycles;
  }
  motion.reference = latest;
  const Eigen::VectorXd remaining = motion.reference - motion.commanded;
  const double far = remaining.cwiseAbs().maxCoeff();
  const double step = options.speed_rad_s * options.cycle_s;
  if (far > 0.0) {
    motion.commanded =
        far <= step ? motion.reference : Eigen::VectorXd(motion.commanded + remaining * (step / far));
    motion.feedback = motion.commanded;
  }
}

// The EgmRobot message of one cycle: feedback, planned reference, states and convergence.
egm::RobotMessage robot_message(std::uint32_t seqno, Clock::time_point start, const Motion& motion,
                                egm::MotorState motors, egm::MciState mci, egm::RapidState rapid,
                                double convergence_rad) {
  egm::RobotMessage out;
  out.seqno = seqno;
  out.time_ms =
      static_cast<std::uint32_t>(std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - start).count());
  out.feedback_joints_deg = to_deg(motion.feedback);
  out.planned_joints_deg = to_deg(motion.reference);
  out.motors = motors;
  out.mci = mci;
  out.rapid = rapid;
  // Converged once the arm has made its move to this reference (not merely
  // when the ramp has caught up): the sensor settles on this flag, so it
  // never returns before the arm's one move.
  out.convergence_met = (motion.feedback - motion.reference).cwiseAbs().maxCoeff() <= convergence_rad &&
                        (motion.reference - motion.settled_at).cwiseAbs().maxCoeff() <= 1e-9;
  return out;
}

}  // namespace

EgmControllerPeer::EgmControllerPeer(servo::RobotArm& arm, EgmControllerPeerOptions options)
    : arm_(arm), options_(options), socket_(options.local, "EGM controller peer") {
  thread_ = std::thread([this] { run(); });
}

EgmControllerPeer::~EgmControllerPeer() {
  stop_ = true;
  thread_.join();
}

void EgmControllerPeer::set_modes(egm::MotorState motors, egm::MciState mci, egm::RapidState rapid) {
  std::lock_guard lock(mutex_);
  motors_ = motors;
  mci_ = mci;
  rapid_ = rapid;
}

void EgmControllerPeer::set_silent(bool silent) {
  std::lock_guard lock(mutex_);
  silent_ = silent;
}

void EgmControllerPeer::run() {
  Motion motion;
  motion.feedback = with_arm_lock(options_.arm_mutex, [&] { return arm_.read_joints(); });
  motion.commanded = motion.reference = motion.settled_at = motion.feedback;
  std::uint32_t seqno = 0;
  const auto start = Clock::now();
  auto next = start;
  const auto cycle = std::chrono::duration_cast<Clock::duration>(Seconds(options_.cycle_s));
  while (!stop_) {
    next += cycle;
    // Take every reference that arrives during this cycle; the last one wins.
    Eigen::VectorXd latest = motion.reference;
    const bool received = receive_references(socket_, next, motion.reference, latest, references_);
    egm::MotorState motors;
    egm::MciState mci;
    egm::RapidState rapid;
    bool silent;
    {
      std::lock_guard lock(mutex_);
      motors = motors_;
      mci = mci_;
      rapid = rapid_;
      silent = silent_;
    }
    const bool guided = motors == egm::MotorState::on && mci == egm::MciState::running &&
                        rapid == egm::RapidState::running;
    if (guided) {
      ramp_toward(motion, latest, received, options_);
      // Within rounding of where the arm already is (degrees on the wire): no move.
      const bool new_target = (motion.reference - motion.settled_at).cwiseAbs().maxCoeff() > 1e-9;
      if (motion.commanded == motion.reference && motion.steady_cycles >= options_.hold_cycles && new_target) {
        try {
          motion.feedback = with_arm_lock(options_.arm_mutex, [&] { return arm_.move_to(motion.reference); });
          ++arm_moves_;
        } catch (const std::exception&) {
          // Refused target (limit): the controller stops EGM with an error.
          std::lock_guard lock(mutex_);
          mci_ = egm::MciState::error;
          motion.feedback = with_arm_lock(options_.arm_mutex, [&] { return arm_.read_joints(); });
          motion.commanded = motion.reference = motion.feedback;
        }
        motion.settled_at = motion.reference;
      }
    }
    if (silent) continue;
    const egm::RobotMessage out = robot_message(++seqno, start, motion, motors, mci, rapid, options_.convergence_rad);
    try {
      socket_.send_to(egm::encode(out), options_.sensor);
    } catch (const DriverError&) {
      // The sensor is not there (yet): keep cycling, as a controller does.
    }
  }
}

}  // namespace pointcal::drivers::peers
