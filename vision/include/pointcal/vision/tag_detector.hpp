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
  /// edges are then refined on the full image (refine_edges). 2 keeps the
  /// corner accuracy of 1 (bench/bench_vision.cpp) at a fraction of the cost;
  /// 1 finds the smallest tags (a black square under about 30 px).
  float quad_decimate = 2.0f;
  /// An integer quad_decimate of 2 or more subsamples (libapriltag keeps one
  /// pixel in quad_decimate^2): the image is low-passed first with a Gaussian
  /// of sigma 0.5 * quad_decimate px (OpenCV, before libapriltag sees it), so
  /// the sensor noise does not alias into thousands of spurious segments. The
  /// same smoothed image is decoded and its edges refined: a symmetric kernel
  /// moves no straight edge, and it averages the noise out of the edge fit.
  bool antialias = true;
  /// The corners are refined on the full-resolution image until they stop
  /// moving (refine_tag_corners): libapriltag's refine_edges moves each edge
  /// once from the decimated quad, so its corners depend on the decimation.
  bool refine_corners = true;
  float quad_sigma = 0.0f;          ///< libapriltag's own Gaussian blur (px) of the decimated image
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
  /// Reuses its buffers from call to call (no allocation per frame once the
  /// image size is stable).
  /// Sorted by id; `rejected`, when given, receives the decoded tags refused.
  std::vector<TagDetection> detect(const cv::Mat& image, std::vector<TagRejection>* rejected = nullptr);

  const TagDetectorOptions& options() const { return options_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  TagDetectorOptions options_;
};

}  // namespace pointcal::vision
