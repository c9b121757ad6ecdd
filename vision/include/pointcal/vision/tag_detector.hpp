#pragma once
/// tag36h11 detection with the AprilTag 3 library (libapriltag), restricted
/// to the tags a fixture declares.
///
/// Corners are returned in the contract's order (CONTRACT.md §7): bottom-left,
/// bottom-right, top-right, top-left of the tag as printed upright, which is
/// the order of libapriltag's det->p[0..3]; in OpenCV's pixel convention
/// ((0, 0) at the centre of the top-left pixel), i.e. libapriltag's
/// coordinates minus 0.5 (CONTRACT.md §1).

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "pointcal/kinematics/fixture.hpp"

namespace pointcal::vision {

struct TagDetectorOptions {
  /// libapriltag's decision margin (mean contrast of the decoded bits, grey
  /// levels); genuine tags on the ViSP photograph and the simulator's frames
  /// score 60-250, false quads rarely above 20.
  double min_decision_margin = 30.0;
  /// Quads are searched on the image decimated by this factor (speed); the
  /// edges are then refined on the full image (refine_edges).
  float quad_decimate = 1.0f;
  float quad_sigma = 0.0f;          ///< Gaussian blur (px) before segmentation
  bool refine_edges = true;
  double decode_sharpening = 0.25;
  int nthreads = 1;                 ///< libapriltag's worker threads for one detect()
  /// A tag with a corner closer than this to the image edge is rejected:
  /// a tag cut by the border has a wrong quad.
  double border_margin_px = 2.0;
};

/// One accepted tag.
struct TagDetection {
  int id = 0;
  std::array<Eigen::Vector2d, 4> corners_px;  ///< bottom-left, bottom-right, top-right, top-left
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  double decision_margin = 0.0;
};

/// A decoded tag that was not accepted, and why.
struct TagRejection {
  int id = 0;
  std::string reason;
};

/// Owns one libapriltag detector. detect() mutates the detector's internal
/// state, so use one TagDetector per thread.
class TagDetector {
 public:
  /// Accepts only `accepted_ids` of family tag36h11, with hamming distance 0.
  explicit TagDetector(std::vector<int> accepted_ids, TagDetectorOptions options = {});
  /// Accepts the fixture's tags; throws std::invalid_argument if one is not tag36h11.
  explicit TagDetector(const kinematics::Fixture& fixture, TagDetectorOptions options = {});
  ~TagDetector();
  TagDetector(const TagDetector&) = delete;
  TagDetector& operator=(const TagDetector&) = delete;
  TagDetector(TagDetector&&) noexcept;
  TagDetector& operator=(TagDetector&&) noexcept;

  /// Detects tags in an 8-bit image (1, 3 or 4 channels; colour is converted
  /// to grey). Throws std::invalid_argument for an empty or non-8-bit image.
  /// Sorted by id; `rejected`, when given, receives the decoded tags refused.
  std::vector<TagDetection> detect(const cv::Mat& image, std::vector<TagRejection>* rejected = nullptr);

  const TagDetectorOptions& options() const { return options_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  TagDetectorOptions options_;
};

}  // namespace pointcal::vision
