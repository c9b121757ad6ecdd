#pragma once
/// The laser spot in a camera image: from a laser-on / laser-off pair (the
/// difference image) or from one image (the brightest compact blob that is
/// not part of the plate's printed pattern), with a sub-pixel centre.
/// Pixels: (0, 0) is the centre of the top-left pixel (OpenCV's convention).

#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "pointcal/vision/tag_detector.hpp"

namespace pointcal::vision {

enum class SpotCentreMethod {
  /// Intensity-weighted centroid over the window. Default: on the simulator's
  /// frames (test_vision_sim) it is as accurate as the fit (worst 0.041 px vs
  /// 0.039 px over 4 spots), much cheaper, and unaffected by saturation.
  centroid,
  gaussian_fit,  ///< least-squares 2D Gaussian over the window's unsaturated pixels
};

struct LaserSpotOptions {
  double min_contrast_grey = 25.0;  ///< the spot's peak above its background
  int min_area_px = 2;              ///< pixels at or above half the peak contrast
  int max_area_px = 400;            ///< larger: not a spot (a reflection, a lit surface)
  int window_radius_px = 5;         ///< centre window: (2r + 1)^2 pixels around the peak
  double saturation_grey = 254.5;   ///< a pixel of the (laser-on) image at or above is saturated
  int max_saturated_px = 60;        ///< more saturated pixels: the centre is unreliable, no spot
  /// A second candidate whose peak reaches this fraction of the brightest one
  /// makes the answer ambiguous: no spot.
  double rival_fraction = 0.5;
  /// Single image only: the background is the grey opening with a square of
  /// this half-size (px); it must exceed the spot's radius.
  int background_radius_px = 7;
  /// Single image only: each detected tag's quad, scaled about its centre by
  /// this factor, is masked (its white bits are compact bright blobs too).
  double tag_mask_scale = 1.4;
  SpotCentreMethod method = SpotCentreMethod::centroid;
};

struct LaserSpotDetection {
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();  ///< sub-pixel centre
  double peak_contrast_grey = 0.0;
  int area_px = 0;       ///< pixels at or above half the peak contrast
  int saturated_px = 0;  ///< saturated pixels in the window
};

/// The spot from a laser-on / laser-off pair of the same view (8-bit, one
/// channel, same size; else std::invalid_argument). nullopt when there is no
/// spot, more than one candidate, or it fails the size or saturation checks.
std::optional<LaserSpotDetection> find_laser_spot(const cv::Mat& laser_on, const cv::Mat& laser_off,
                                                  const LaserSpotOptions& options = {});

/// The spot from one image (8-bit, one channel), ignoring the areas of the
/// detected tags: contrast above the local bright surface (grey opening then
/// dilation), so it needs a spot brighter than the surface around it (the
/// white plate: yes; a dark PSD window inside a grey housing: not always; use
/// the pair there). Same nullopt rules as the pair version.
std::optional<LaserSpotDetection> find_laser_spot_single(const cv::Mat& image, const std::vector<TagDetection>& tags,
                                                         const LaserSpotOptions& options = {});

}  // namespace pointcal::vision
