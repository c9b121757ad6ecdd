#pragma once
// Internal to vision/src: the search for one spot in a contrast image that
// the grey (laser_spot.cpp) and colour (laser_spot_colour.cpp) paths share.
#include <functional>
#include <string>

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
  /// Centre window at least the candidate's extent + 2 px (an over-exposed
  /// colour spot is wider than the grey window); false: the fixed window.
  bool window_fits_blob = false;
  /// A spot with clipped pixels is centred by the Gaussian fit over its
  /// unclipped tail (the clipped plateau's sharp rim, sampled by the pixel
  /// grid, biases a centroid by up to a tenth of a pixel); the centroid stays
  /// when the fit fails.
  bool fit_when_clipped = false;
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

/// The colour paths (laser_spot_colour.cpp); images are CV_8UC3, checked by the caller.
LaserSpotResult locate_colour_pair(const cv::Mat& laser_on, const cv::Mat& laser_off, const LaserSpotOptions& options);
LaserSpotResult locate_colour_single(const cv::Mat& image, const LaserSpotOptions& options);

}  // namespace pointcal::vision::detail
