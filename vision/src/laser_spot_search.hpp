#pragma once
// Internal to vision/src: the search for one spot in a contrast image that
// the grey (laser_spot.cpp) and colour (laser_spot_colour.cpp) paths share.
#include <functional>
#include <optional>
#include <string>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "pointcal/vision/laser_spot.hpp"

namespace pointcal::vision::detail {

/// Signed contrast of one pixel, for the Gaussian fit (which needs the
/// noise below the background too, not the clipped 8-bit contrast).
using SignedContrast = std::function<double(int row, int col)>;

/// What one path asks of the search.
struct ContrastSearch {
  double min_contrast = 25.0;     ///< the spot's peak contrast at least
  int max_saturated_px = 60;      ///< more clipped pixels in the window: no spot
  /// Centre window at least half the candidate's extent + 3 px about its
  /// box's centre (an over-exposed colour spot is wider than the grey
  /// window); false: the fixed window about the peak.
  bool window_fits_blob = false;
  /// A spot with clipped pixels is centred from its unclipped ring
  /// (centre_clipped_spot: the clipped plateau's sharp rim, sampled by the
  /// pixel grid, biases a centroid by up to 0.3 px), or refused when the ring
  /// and the core disagree; an unclipped one as the method says (the
  /// Gaussian fit started wide).
  bool centre_clipped_from_ring = false;
  /// >= 0: candidates are searched within this margin of the pixels reaching
  /// min_contrast (not over every pixel above half of it); -1: everywhere.
  int roi_margin_px = -1;
  std::string what = "brightness";  ///< what the contrast is, for the reasons
};

/// Finds and centres the spot in `contrast` (8-bit, the positive part of the
/// contrast). `saturation_source` (8-bit, one channel, same size) is the image
/// whose pixels at or above `saturation_level` count as clipped.
LaserSpotResult spot_from_contrast(const cv::Mat& contrast, const cv::Mat& saturation_source, double saturation_level,
                                   const SignedContrast& signed_at, const LaserSpotOptions& options,
                                   const ContrastSearch& search);

/// A centre, or none and the reason.
struct ClippedCentre {
  std::optional<Eigen::Vector2d> centre;
  std::string reason;      ///< empty when `centre` is set
  bool core_clips = true;  ///< false: what clips in the window is not the spot's core; centre it as unclipped
};

/// The centre of a spot whose core clips (laser_spot_clipped.cpp): circles
/// fitted to where the signed contrast of the window (centre `p`, radius
/// `rw`; the pixels of `clipped_source` at or above `saturation_level` left
/// out) crosses 15, 30 and 45 % of `plateau` (the filled core's contrast),
/// with one centre. None (the reason says why and what to do) when fewer than
/// two levels' crossings make a circle around the core, when the levels alone
/// disagree on the centre by more than 0.3 px, or when it lies more than 1 px
/// from the centroid of the spot's clipped core (the 8-connected clipped
/// pixels at the window's weighted centroid `centroid`, from which the
/// crossings are also searched). A core of at most 20 clipped pixels whose
/// ring makes no two circles keeps `centroid`. When no clipped pixel lies
/// within 1.5 px of `centroid`, the spot itself does not clip (`core_clips`
/// false: a glint or a lamp clips beside it). docs/COLOUR.md.
ClippedCentre centre_clipped_spot(const cv::Point& p, int rw, const cv::Mat& clipped_source, double saturation_level,
                                  const SignedContrast& signed_at, double plateau, const Eigen::Vector2d& centroid);

/// The colour paths (laser_spot_colour.cpp); images are CV_8UC3, checked by the caller.
LaserSpotResult locate_colour_pair(const cv::Mat& laser_on, const cv::Mat& laser_off, const LaserSpotOptions& options);
LaserSpotResult locate_colour_single(const cv::Mat& image, const LaserSpotOptions& options);

}  // namespace pointcal::vision::detail
