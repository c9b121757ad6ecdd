#pragma once
/// A recorded calibration session (CONTRACT.md §5): a directory holding
/// dataset.yaml and the image files it names, relative to the directory.

#include <filesystem>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/datasets/contact.hpp"
#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/kinematics/laser_beam.hpp"
#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/records/record.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::datasets {

/// What the simulator knows and calibration never reads.
struct GroundTruth {
  Eigen::VectorXd joint_offsets_rad;                                  ///< delta, one per joint
  Eigen::Isometry3d T_base_fixture = Eigen::Isometry3d::Identity();  ///< mm
};

struct Dataset {
  kinematics::RobotModel robot;
  kinematics::LaserBeam laser;
  std::optional<vision::CameraModel> camera;
  kinematics::Fixture fixture;
  std::optional<records::HardwareNoise> noise;
  std::vector<records::Record> records;
  std::vector<records::CameraFrame> frames;
  std::optional<GroundTruth> ground_truth;
  /// Optional key `T_base_fixture_estimate` (an extension of CONTRACT.md §5):
  /// the session's own vision estimate of the fixture pose, so that an
  /// offline calibration starts where the online one did. Never the truth.
  std::optional<Eigen::Isometry3d> T_base_fixture_estimate;
  /// CONTRACT.md §5b (1.1): a contact (ball-in-socket) dataset. When set,
  /// `laser` and `fixture` are absent from the file (left default here),
  /// every record's target names a socket and no record has PSD readings;
  /// `noise` holds joint_rad only (noise.contact_mm is contact->contact_noise_mm).
  std::optional<ContactSetup> contact;
};

/// Reads and validates dir/dataset.yaml: format pointcal-dataset, version 1;
/// record ids unique; every record's target a fixture target, joints one per
/// robot joint, PSD ids declared, readings finite, images existing files
/// relative to `dir`; frames likewise. Throws FileError naming the file, the
/// key path and the record, e.g. "records[3] (id 7).joints: expected 6 values, got 5".
/// With a `contact:` section (§5b) `laser:` and `fixture:` are not read, and
/// records must target sockets and carry no `psd`.
Dataset read_dataset(const std::filesystem::path& dir);

/// Checks `dataset` as read_dataset would (except image files); `file`
/// names it in the FileError.
void validate_dataset(const Dataset& dataset, const std::filesystem::path& file);

/// The text of dataset.yaml for `dataset` (validated first).
std::string dataset_to_yaml(const Dataset& dataset);

/// Creates `dir` if needed and writes dir/dataset.yaml atomically (validated first).
void write_dataset(const std::filesystem::path& dir, const Dataset& dataset);

/// Records a session as it runs: every append is on disk (dataset.yaml
/// rewritten atomically) before it returns, so an interrupted session loses
/// at most the pose in progress and resumes from the file.
class DatasetWriter {
 public:
  /// Starts a dataset in `dir` (created if needed) from `header` (robot,
  /// laser, camera, fixture, noise, and usually no records yet) and writes it.
  /// Refuses (FileError) when dir/dataset.yaml exists, unless `overwrite`.
  static DatasetWriter create(const std::filesystem::path& dir, Dataset header, bool overwrite = false);
  /// Continues the dataset already in `dir` (read and validated).
  static DatasetWriter resume(const std::filesystem::path& dir);

  /// Validates `record` against the dataset (id unused, target known, joint
  /// count, PSD ids, finite readings, image files present in the directory)
  /// and writes it. On failure nothing changes, in memory or on disk.
  void append(const records::Record& record);
  /// Same for a camera frame (its image must already exist in the directory).
  void append_frame(const records::CameraFrame& frame);
  /// Sets the ground truth (simulator only) and writes.
  void set_ground_truth(const GroundTruth& truth);
  /// Records the session's vision estimate of T_base_fixture (durable on return).
  void set_fixture_estimate(const Eigen::Isometry3d& T_base_fixture);

  const Dataset& dataset() const { return dataset_; }
  const std::filesystem::path& directory() const { return dir_; }

 private:
  DatasetWriter(std::filesystem::path dir, Dataset dataset);
  void write_or_throw();

  std::filesystem::path dir_;
  Dataset dataset_;
};

}  // namespace pointcal::datasets
