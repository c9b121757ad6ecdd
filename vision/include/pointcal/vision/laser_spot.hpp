#pragma once
/// The laser spot in a camera image: from a laser-on / laser-off pair (the
/// difference image) or from one image (the brightest compact blob that is
/// not part of the plate's printed pattern), with a sub-pixel centre.
/// Pixels: (0, 0) is the centre of the top-left pixel (OpenCV's convention).
///
/// Grey frames (CV_8UC1) are searched by brightness. Colour frames (CV_8UC3,
/// OpenCV's BGR order) are searched in a chroma image of the laser's colour
/// (docs/COLOUR.md): for red, R - max(G, B), so white lamps, glints, edges
/// and tag bits (all neutral) never look like the spot; where the laser's
/// channel clips (the over-exposed white core of a bright spot), the ring
/// around the clipped pixels decides: laser-coloured, the core takes the
/// ring's chroma; neutral (a lamp, a glint), it stays out.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "pointcal/kinematics/laser_beam.hpp"
#include "pointcal/vision/tag_detector.hpp"

namespace pointcal::vision {

/// The colour channel of an 8-bit BGR frame that a laser of this wavelength
/// lights most: blue below 490 nm, green from 490 to 575 nm, red above.
enum class LaserChannel { blue = 0, green = 1, red = 2 };  ///< values are BGR channel indices
LaserChannel laser_channel(double wavelength_nm);
const char* to_string(LaserChannel channel);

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

  // Colour frames only (CV_8UC3, BGR).
  /// The laser's wavelength, nm (the laser section's `colour`); picks the
  /// channel of the chroma image (laser_channel).
  double laser_wavelength_nm = kinematics::kDefaultLaserWavelengthNm;
  /// The spot's chroma (laser channel minus the larger other channel) above
  /// the plate's. A white plate leaves the spot 255 - plate grey of headroom
  /// in the laser's channel, so this is lower than min_contrast_grey.
  double min_contrast_chroma = 12.0;
  /// Single colour image: the plate's chroma is the grey opening of the
  /// chroma image with a square of this half-size (px), larger than the
  /// biggest (over-exposed) spot's radius.
  int colour_background_radius_px = 12;
  /// A pixel whose laser channel is at or above this is clipped (its chroma
  /// then comes from the ring around it).
  double colour_saturation = 254.5;
};

struct LaserSpotDetection {
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();  ///< sub-pixel centre
  double peak_contrast_grey = 0.0;
  int area_px = 0;       ///< pixels at or above half the peak contrast
  int saturated_px = 0;  ///< saturated pixels in the window
};

/// A search's answer: the spot, or none and the reason (one sentence, e.g.
/// "ambiguous: a second blob of the laser's colour ...").
struct LaserSpotResult {
  std::optional<LaserSpotDetection> spot;
  std::string reason;  ///< empty when `spot` is set
};

/// The spot from a laser-on / laser-off pair of the same view: both 8-bit,
/// same size and same channel count, one channel (grey) or three (BGR);
/// else std::invalid_argument. No spot when there is none, more than one
/// candidate, or it fails the size or (grey only) saturation checks.
LaserSpotResult locate_laser_spot(const cv::Mat& laser_on, const cv::Mat& laser_off,
                                  const LaserSpotOptions& options = {});

/// The spot from one image (8-bit, one channel or BGR). Grey: as
/// find_laser_spot_single. Colour: the chroma above the plate's, tags not
/// masked (they are neutral; a spot on a tag is a spot).
LaserSpotResult locate_laser_spot_single(const cv::Mat& image, const std::vector<TagDetection>& tags,
                                         const LaserSpotOptions& options = {});

/// The spot from a laser-on / laser-off pair of the same view (8-bit, one
/// channel or BGR, same size; else std::invalid_argument). nullopt when there
/// is no spot, more than one candidate, or it fails the size or saturation
/// checks (locate_laser_spot says why).
std::optional<LaserSpotDetection> find_laser_spot(const cv::Mat& laser_on, const cv::Mat& laser_off,
                                                  const LaserSpotOptions& options = {});

/// The spot from one image (8-bit, one channel or BGR), ignoring the areas of the
/// detected tags: contrast above the local bright surface (grey opening then
/// dilation), so it needs a spot brighter than the surface around it (the
/// white plate: yes; a dark PSD window inside a grey housing: not always; use
/// the pair there). Same nullopt rules as the pair version.
std::optional<LaserSpotDetection> find_laser_spot_single(const cv::Mat& image, const std::vector<TagDetection>& tags,
                                                         const LaserSpotOptions& options = {});

}  // namespace pointcal::vision
