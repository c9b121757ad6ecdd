#pragma once
/// What a calibration session records (CONTRACT.md §5): one record per
/// aligned pose, camera frames, and the noise of the hardware. The servo
/// writes these, datasets reads and writes them, the solver fits them.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pointcal/records/fault_event.hpp"

namespace pointcal::records {

/// A PSD reading: where the beam crosses the active face, in the PSD frame (mm).
struct PsdReading {
  double x_mm = 0.0;
  double y_mm = 0.0;
  double intensity = 0.0;  ///< relative, 0..1
  /// Device reads averaged into x and y (an extension of CONTRACT.md §5,
  /// optional key `reads`): the session records the mean of several reads,
  /// whose noise is the single read's sigma (`noise.psd_mm`) / sqrt(reads).
  int reads = 1;
};

/// How an aligned pose was reached.
struct AlignmentLog {
  int moves = 0;                 ///< robot moves from the start of the pose to aligned
  double seconds = 0.0;          ///< robot time spent on them
  std::vector<double> error_mm;  ///< chain error norm after each fine step
  /// Extensions of CONTRACT.md §5 (optional keys `pose`, `faults`): the
  /// planned pose's index in the session plan (what a resumed session skips),
  /// and the faults met while reaching this pose.
  std::optional<int> pose_index;
  std::vector<FaultEvent> faults;
};

/// One aligned pose.
struct Record {
  int id = 0;
  std::string target;                        ///< a fixture target id
  Eigen::VectorXd joints;                    ///< readings q, rad, one per joint
  std::map<std::string, PsdReading> psd;     ///< by PSD id; a PSD not lit is absent
  std::vector<std::string> images;           ///< relative to the dataset directory
  std::optional<std::string> time;           ///< ISO 8601
  std::optional<AlignmentLog> alignment;
};

/// A camera frame taken during the session.
struct CameraFrame {
  std::string image;        ///< relative to the dataset directory
  Eigen::VectorXd joints;   ///< readings q at which it was taken, rad
  bool laser_on = false;
};

/// 1-sigma of the session's hardware.
struct HardwareNoise {
  double joint_rad = 1.0e-5;  ///< joint reading (robot repeatability), per joint
  double psd_mm = 0.002;      ///< PSD reading
};

}  // namespace pointcal::records
