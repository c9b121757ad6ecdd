#pragma once
/// The online calibration session: find the fixture, plan the poses, and for
/// each pose move there, align coarsely on the camera and finely on the PSDs,
/// and record. Failure is normal: a pose that cannot be aligned gets its own
/// message and is skipped; the summary lists what happened. Every command to
/// the arm goes through an ArmGuard (limits and step size, whatever the
/// estimates say).
///
/// The session knows only servo's device interfaces; where records go is the
/// caller's RecordSink (the app writes a contract dataset with it).

#include <functional>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "pointcal/servo/arm_guard.hpp"
#include "pointcal/servo/cell_refinement.hpp"
#include "pointcal/servo/cell_model.hpp"
#include "pointcal/servo/coarse_alignment.hpp"
#include "pointcal/servo/devices.hpp"
#include "pointcal/servo/faults.hpp"
#include "pointcal/servo/fine_alignment.hpp"
#include "pointcal/servo/fixture_localisation.hpp"
#include "pointcal/servo/pose_planner.hpp"
#include "pointcal/records/record.hpp"
#include "pointcal/vision/laser_spot.hpp"

namespace pointcal::servo {

/// Where the session's output goes. append() must make the record durable
/// before it returns (the next pose starts only then).
class RecordSink {
 public:
  virtual ~RecordSink() = default;
  virtual void append(const records::Record& record) = 0;
  /// A camera frame; the sink stores `image` and fills frame.image. Called
  /// only when wants_images().
  virtual void append_frame(const cv::Mat& image, records::CameraFrame frame) = 0;
  /// Stores an image of a record; returns its path relative to the dataset.
  virtual std::string save_record_image(const cv::Mat& image, int record_id) = 0;
  virtual bool wants_images() const { return false; }
};

/// The cell's devices, owned by the caller.
struct Devices {
  RobotArm& arm;
  PsdArray& psds;
  Camera& camera;
  Laser& laser;
};

struct SessionOptions {
  std::vector<Eigen::VectorXd> view_joints;  ///< one or more views from which the camera sees the fixture
  /// Views to add around a view that sees no tag: each joint by +-step (in
  /// turn) until a view sees the fixture or `max_search_views` were tried.
  double search_step_rad = 0.12;
  int max_search_views = 12;
  /// Skip localisation and start from this estimate (tests, robustness sweeps).
  std::optional<Eigen::Isometry3d> initial_T_base_fixture;
  /// Re-estimate the fixture from the tags seen at each pose and fuse it in.
  bool relocalise_each_pose = true;
  FixtureFusionOptions fusion;
  PosePlanOptions plan;
  /// Chooses the poses once the fixture is located, from its estimate and
  /// the arm's current readings; empty: plan_poses(model, estimate, q, plan).
  /// The app sets a planner that chooses by observability (which needs the
  /// solver, so it cannot live in servo).
  std::function<PosePlan(const CellModel& model, const Eigen::Isometry3d& T_base_fixture, const Eigen::VectorXd& q)>
      planner;
  ArmGuardOptions guard;
  CoarseOptions coarse;
  FineAlignmentOptions fine;
  /// The spot search; on colour frames its laser_wavelength_nm is the cell
  /// model's laser colour when the laser section names one.
  vision::LaserSpotOptions spot;
  /// After each aligned pose, refine the model (fixture pose, laser mount,
  /// PSDs, joint offsets, with priors) from the aligned beams and steer the
  /// later poses by it (see cell_refinement.hpp); the summary's fixture
  /// estimate is then the refined one.
  bool refine_from_aligned = true;
  CellRefinementOptions refinement;
  int max_reacquisitions = 3;  ///< back-offs after a PSD is lost before the pose is given up
  /// The hardware's noise (the dataset's `noise:`): with it the fine stage
  /// filters the landing scatter (FineAlignmentOptions::joint_noise_rad) and
  /// gates PSD reads by their noise. Absent: no noise model.
  std::optional<records::HardwareNoise> noise;
  /// Fine observations average this many PSD reads (robust: the median's
  /// neighbourhood, a PSD dark in most reads is dark) ...
  int reads_per_observation = 4;
  /// ... and read again, up to this many, while the verdict "within
  /// tolerance" is closer to the tolerance than twice the mean's noise.
  int max_reads_per_observation = 16;
  /// Resuming (e.g. `pointcal simulate --resume`): planned pose indices
  /// already recorded, which are skipped, and the id of the next record.
  std::set<int> skip_poses;
  int first_record_id = 0;
  /// Coarse stage: whether the first PSD is lit is two reads that must
  /// agree (same PSDs lit, x and y within this, mm); otherwise up to five
  /// decide and the odd ones are faults (dropout or spike). The fine stage's
  /// observations (reads_per_observation) note the reads they reject too.
  double psd_agreement_mm = 0.02;
  int max_frame_retries = 3;   ///< re-grabs after a lost frame (DeviceRefusal) before the pose fails
  int max_spot_retries = 2;    ///< re-grabbed frame pairs when no single spot is found
  /// A tag whose projected corners all lie this far (px) inside the image,
  /// facing the camera and at least min_tag_px across, is expected in a frame.
  double tag_expected_margin_px = 20.0;
  double min_tag_px = 30.0;
};

enum class PoseResult {
  aligned,
  ik_failure,        ///< no IK solution for the pose under the current estimate
  guard_refused,     ///< the guard refused a command (limit or step size)
  spot_not_found,    ///< the camera saw no laser spot
  psd_not_lit,       ///< coarse alignment did not light the first PSD
  psd_lost,          ///< a PSD went dark during fine alignment and could not be re-acquired
  diverged,
  not_converged,     ///< iteration limit
  joint_limit,       ///< the fine step was blocked by a joint limit
  model_failed,      ///< the model could not trace the chain
  device_fault,      ///< a device kept refusing (frames lost) or PSD readings did not settle
};
const char* to_string(PoseResult result);

struct PoseOutcome {
  int pose_index = 0;
  std::string target;
  PoseResult result = PoseResult::aligned;
  std::string message;          ///< empty when aligned, else "<result>: why"
  int moves = 0;
  double seconds = 0.0;
  int coarse_steps = 0, fine_steps = 0, reacquisitions = 0;
  /// Largest coordinate of the last reading (mm): the PSD readings once
  /// fine alignment has one, before that the camera's estimate of the spot
  /// on the first PSD; nullopt when the pose failed before any reading.
  std::optional<double> final_error_mm;
  std::vector<double> error_mm; ///< chain error norm at each fine observation
  std::optional<int> record_id;
  std::vector<records::FaultEvent> faults;  ///< met during this pose (also in its record)
};

struct SessionSummary {
  bool fixture_found = false;
  std::string fixture_message;           ///< why not, when not found
  Eigen::Isometry3d T_base_fixture = Eigen::Isometry3d::Identity();  ///< the estimate at the end
  int views_used = 0, views_tried = 0;
  std::vector<std::string> plan_messages;
  int planned = 0, aligned = 0;
  std::vector<PoseOutcome> poses;
  int moves = 0;                         ///< all moves, localisation included
  int moves_after_first_sighting = 0;
  double seconds = 0.0;
  int guard_refusals = 0;
  double largest_servo_step_rad = 0.0;
  std::vector<records::FaultEvent> faults;        ///< every fault, localisation included, in order
  int skipped = 0;                       ///< planned poses skipped as already recorded (resume)
};

/// Why a session planned no pose, for its one error line: the planner's
/// messages (which targets, how many feasible candidates).
std::string no_pose_planned(const SessionSummary& summary);

/// One line of progress per stage of a pose.
struct PoseProgress {
  int pose_index = 0, pose_count = 0;
  std::string target;
  std::string stage;      ///< "transfer", "coarse", "fine", "aligned", "failed"
  int iterations = 0;
  /// The stage's last residual (mm): the error norm of the readings, the
  /// camera's spot-to-PSD distance in "coarse"; nullopt when there is no reading yet.
  std::optional<double> residual_mm;
  std::string message;
};
using ProgressCallback = std::function<void(const PoseProgress&)>;

class Session {
 public:
  /// Throws std::invalid_argument for an invalid model, no view joints
  /// (unless initial_T_base_fixture), or view joints of the wrong size.
  Session(CellModel model, SessionOptions options);

  /// Runs the whole session. Device exceptions propagate (a device failure
  /// is not a numerical outcome); everything else ends up in the summary.
  SessionSummary run(Devices devices, RecordSink& sink, const ProgressCallback& progress = {});

  const CellModel& model() const { return model_; }
  const SessionOptions& options() const { return options_; }

 private:
  CellModel model_;
  SessionOptions options_;
};

}  // namespace pointcal::servo
