#pragma once
/// The hardware a calibration session talks to: a robot arm, the fixture's
/// PSDs, the wrist camera and the laser. The simulator (sim/) and real
/// drivers (drivers/) implement these; the pipeline sees nothing else.
///
/// Units and frames as CONTRACT.md §1: joint readings in rad (the
/// controller's q, before any zero offset), PSD readings in mm in each PSD's
/// frame, images in pixels. Every call blocks until its effect is complete.
/// Misuse (wrong joint count, out-of-limit or non-finite target) and device
/// failure raise exceptions with a message naming the device and the value.

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pointcal/records/record.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::servo {

/// A serial arm positioned by joint readings.
class RobotArm {
 public:
  virtual ~RobotArm() = default;

  /// Number of joints N; every joint vector has this size.
  virtual int joint_count() const = 0;

  /// Per joint [min, max] of the reading q, rad. A target outside is refused.
  virtual std::vector<std::pair<double, double>> joint_limits() const = 0;

  /// The current joint readings q (rad), as the controller reports them.
  virtual Eigen::VectorXd read_joints() = 0;

  /// Moves to the readings `q_target` (rad) and blocks until the arm has
  /// settled; returns the settled readings (equal to the target to within
  /// the encoder resolution; the joints' true positions scatter about them
  /// by the arm's repeatability, which no reading shows).
  /// Throws std::invalid_argument naming the joint for a wrong size, a
  /// non-finite value or a target outside joint_limits(); the arm does not move then.
  virtual Eigen::VectorXd move_to(const Eigen::VectorXd& q_target) = 0;
};

/// The fixture's PSDs, read together.
class PsdArray {
 public:
  virtual ~PsdArray() = default;

  /// Every PSD of the fixture by id: where the light crosses its active face
  /// (x, y in mm, PSD frame, CONTRACT.md §4) and the relative intensity, or
  /// std::nullopt when no light falls on its active area ("not lit").
  virtual std::map<std::string, std::optional<records::PsdReading>> read() = 0;
};

/// The wrist camera.
class Camera {
 public:
  virtual ~Camera() = default;

  /// Takes one frame: CV_8UC1, model().height_px rows x model().width_px columns.
  virtual cv::Mat grab() = 0;

  /// Its intrinsics and hand-eye transform as the pipeline knows them
  /// (nominal or calibrated, not necessarily the truth).
  virtual const vision::CameraModel& model() const = 0;
};

/// The laser on the flange.
class Laser {
 public:
  virtual ~Laser() = default;

  /// Switches the beam on or off; returns once the change is in effect.
  virtual void set_on(bool on) = 0;
  virtual bool is_on() const = 0;
};

/// What the session has cost so far, for the alignment log (CONTRACT.md §5).
struct MotionCount {
  int moves = 0;         ///< completed move_to calls
  double seconds = 0.0;  ///< robot time: motion plus settling, s
};

/// Optional: an arm that accounts for its own motion (the simulator does;
/// a driver may measure wall time instead).
class MotionCounter {
 public:
  virtual ~MotionCounter() = default;
  virtual MotionCount motion_count() const = 0;
};

}  // namespace pointcal::servo
