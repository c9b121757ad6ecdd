#include "pointcal/vision/laser_spot.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <functional>
#include <sstream>
#include <stdexcept>

#include <ceres/ceres.h>
#include <opencv2/imgproc.hpp>

#include "laser_spot_search.hpp"

namespace pointcal::vision {

namespace {

void check_image(const cv::Mat& image, const char* what) {
  if (image.empty()) throw std::invalid_argument(std::string("laser spot: ") + what + " image is empty");
  if (image.type() != CV_8UC1 && image.type() != CV_8UC3)
    throw std::invalid_argument(std::string("laser spot: ") + what +
                                " image must be 8-bit, one channel (grey) or three (BGR)");
}

std::string fmt(double value) {
  std::ostringstream out;
  out.precision(3);
  out << value;
  return out.str();
}

LaserSpotResult none(std::string reason) { return {std::nullopt, std::move(reason)}; }

/// Residual of one pixel against a circular Gaussian plus a constant.
struct GaussianSpotError {
  GaussianSpotError(double u, double v, double value) : u(u), v(v), value(value) {}
  template <typename T> bool operator()(const T* p, T* residual) const {
    // p = (u0, v0, amplitude, log sigma, background)
    const T du = T(u) - p[0], dv = T(v) - p[1];
    const T s = exp(p[3]);
    residual[0] = p[2] * exp(-(du * du + dv * dv) / (T(2) * s * s)) + p[4] - T(value);
    return true;
  }
  static ceres::CostFunction* Create(double u, double v, double value) {
    return new ceres::AutoDiffCostFunction<GaussianSpotError, 1, 5>(new GaussianSpotError(u, v, value));
  }
  double u, v, value;
};

/// All the window's unclipped pixels against one circular Gaussian plus a
/// constant, as one residual block (the colour path's fit: a block per
/// pixel costs more in problem building than in solving).
struct GaussianWindowError {
  struct Sample {
    double u, v, value;
  };
  explicit GaussianWindowError(std::vector<Sample> samples) : samples(std::move(samples)) {}
  template <typename T> bool operator()(const T* p, T* residual) const {
    const T s = exp(p[3]);
    const T inv_two_s2 = T(1) / (T(2) * s * s);
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const T du = T(samples[i].u) - p[0], dv = T(samples[i].v) - p[1];
      residual[i] = p[2] * exp(-(du * du + dv * dv) * inv_two_s2) + p[4] - T(samples[i].value);
    }
    return true;
  }
  std::vector<Sample> samples;
};

/// The colour path's Gaussian fit of an unclipped spot over the window,
/// started wide and high (the spot may be wider than the grey path's).
/// False when the fit is unusable.
bool gaussian_refine_wide(LaserSpotDetection& spot, const cv::Point& p, int rw, const cv::Mat& saturation_source,
                          double saturation_level, const detail::SignedContrast& signed_at) {
  std::vector<GaussianWindowError::Sample> samples;
  for (int r = p.y - rw; r <= p.y + rw; ++r)
    for (int c = p.x - rw; c <= p.x + rw; ++c)
      if (saturation_source.at<std::uint8_t>(r, c) < saturation_level) samples.push_back({double(c), double(r), signed_at(r, c)});
  if (samples.size() < 8) return false;
  const int n = static_cast<int>(samples.size());
  double params[5] = {spot.pixel_px.x(), spot.pixel_px.y(), 4.0 * spot.peak_contrast_grey,
                      std::log(std::max(1.0, std::sqrt(spot.area_px / M_PI))), 0.0};
  ceres::Problem problem;
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<GaussianWindowError, ceres::DYNAMIC, 5>(
                               new GaussianWindowError(std::move(samples)), n),
                           nullptr, params);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 50;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const Eigen::Vector2d fitted(params[0], params[1]);
  if (!summary.IsSolutionUsable() || !fitted.allFinite() || (fitted - spot.pixel_px).norm() > rw) return false;
  spot.pixel_px = fitted;
  return true;
}

/// Refines the centroid `spot` by a Gaussian fit over the window's unclipped
/// pixels; false when the fit is unusable.
bool gaussian_refine(LaserSpotDetection& spot, const cv::Point& p, int rw, const cv::Mat& saturation_source,
                     double saturation_level, const detail::SignedContrast& signed_at) {
  double params[5] = {spot.pixel_px.x(), spot.pixel_px.y(), spot.peak_contrast_grey, std::log(1.0), 0.0};
  ceres::Problem problem;
  int used = 0;
  for (int r = p.y - rw; r <= p.y + rw; ++r)
    for (int c = p.x - rw; c <= p.x + rw; ++c) {
      if (saturation_source.at<std::uint8_t>(r, c) >= saturation_level) continue;  // clipped: not Gaussian
      problem.AddResidualBlock(GaussianSpotError::Create(c, r, signed_at(r, c)), nullptr, params);
      ++used;
    }
  if (used < 8) return false;
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 50;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const Eigen::Vector2d fitted(params[0], params[1]);
  if (!summary.IsSolutionUsable() || !fitted.allFinite() || (fitted - spot.pixel_px).norm() > rw) return false;
  spot.pixel_px = fitted;
  return true;
}

/// The candidates of a contrast image: connected regions above half the
/// threshold, with each one's peak (roi coordinates) and bounding box.
struct Candidates {
  cv::Rect roi;
  cv::Mat labels, stats, centroids;
  std::vector<double> peaks;
  std::vector<cv::Point> peak_at;
  int count() const { return static_cast<int>(peaks.size()); }
  cv::Rect box(int i) const {
    return {stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP), stats.at<int>(i, cv::CC_STAT_WIDTH),
            stats.at<int>(i, cv::CC_STAT_HEIGHT)};
  }
};

// Every candidate lies inside the bounding box of the mask; searching and
// labelling only that box gives the same regions and peaks as the whole
// image at a fraction of the cost (one spot: a few dozen pixels instead of a
// megapixel).
// With `margin_px` >= 0 the box is that of the peaks (>= min_contrast)
// widened by the margin: isolated noise above half the threshold then does
// not stretch it over the whole frame (the colour path; a region reaching
// beyond the margin is cut there).
Candidates find_candidates(const cv::Mat& contrast, double min_contrast, int margin_px) {
  Candidates k;
  const cv::Mat full_mask = contrast >= 0.5 * min_contrast;
  if (margin_px < 0) {
    k.roi = cv::boundingRect(full_mask);
  } else {
    const cv::Rect peaks = cv::boundingRect(contrast >= min_contrast);
    if (!peaks.empty())
      k.roi = cv::Rect(peaks.x - margin_px, peaks.y - margin_px, peaks.width + 2 * margin_px,
                       peaks.height + 2 * margin_px) &
              cv::Rect(0, 0, contrast.cols, contrast.rows);
  }
  if (k.roi.empty()) return k;
  const cv::Mat c8 = contrast(k.roi);
  double peak = 0;
  cv::minMaxLoc(c8, nullptr, &peak);
  if (peak < min_contrast) return k;
  const int n = cv::connectedComponentsWithStats(full_mask(k.roi), k.labels, k.stats, k.centroids, 8, CV_32S);
  k.peaks.assign(n, 0.0);
  k.peak_at.assign(n, cv::Point());
  for (int i = 1; i < n; ++i) {
    const cv::Rect box = k.box(i);
    cv::Point at;
    cv::minMaxLoc(c8(box), nullptr, &k.peaks[i], nullptr, &at, k.labels(box) == i);
    k.peak_at[i] = at + box.tl();
  }
  return k;
}

}  // namespace

namespace detail {

LaserSpotResult spot_from_contrast(const cv::Mat& contrast, const cv::Mat& saturation_source, double saturation_level,
                                   const SignedContrast& signed_at, const LaserSpotOptions& o,
                                   const ContrastSearch& search) {
  const Candidates k = find_candidates(contrast, search.min_contrast, search.roi_margin_px);
  int best = -1;
  for (int i = 1; i < k.count(); ++i)
    if (k.peaks[i] >= search.min_contrast && (best < 0 || k.peaks[i] > k.peaks[best])) best = i;
  if (best < 0)
    return none("no spot: no blob's " + search.what + " stands " + fmt(search.min_contrast) + " above its background");
  for (int i = 1; i < k.count(); ++i)
    if (i != best && k.peaks[i] >= search.min_contrast && k.peaks[i] >= o.rival_fraction * k.peaks[best])
      return none("ambiguous: two spot-like blobs of " + search.what + " (peaks " + fmt(k.peaks[best]) + " and " +
                  fmt(k.peaks[i]) + ")");  // two spots (or a spot and a glint): refuse to guess

  LaserSpotDetection spot;
  spot.peak_contrast_grey = k.peaks[best];
  const cv::Rect box = k.box(best);
  const cv::Mat c8 = contrast(k.roi);
  for (int r = box.y; r < box.y + box.height; ++r)
    for (int c = box.x; c < box.x + box.width; ++c)
      if (k.labels.at<int>(r, c) == best && c8.at<std::uint8_t>(r, c) >= 0.5 * k.peaks[best]) ++spot.area_px;
  if (spot.area_px < o.min_area_px || spot.area_px > o.max_area_px)
    return none("not a spot: the strongest blob covers " + std::to_string(spot.area_px) +
                " px at half its peak, outside " + std::to_string(o.min_area_px) + ".." + std::to_string(o.max_area_px));

  // From here on, whole-image coordinates. The window is centred on the
  // peak; a blob-sized window on the blob's box instead (the peak of a
  // filled over-exposed core may lie anywhere on its plateau).
  cv::Point p = k.peak_at[best] + k.roi.tl();
  int rw = o.window_radius_px;
  if (search.window_fits_blob) {
    p = k.roi.tl() + cv::Point(box.x + box.width / 2, box.y + box.height / 2);
    rw = std::max(rw, std::max(box.width, box.height) / 2 + 3);
  }
  if (p.x - rw < 0 || p.y - rw < 0 || p.x + rw >= contrast.cols || p.y + rw >= contrast.rows)
    return none("the spot at (" + std::to_string(p.x) + ", " + std::to_string(p.y) +
                ") is cut by the image border");  // its centre would be biased
  for (int r = p.y - rw; r <= p.y + rw; ++r)
    for (int c = p.x - rw; c <= p.x + rw; ++c)
      if (saturation_source.at<std::uint8_t>(r, c) >= saturation_level) ++spot.saturated_px;
  if (spot.saturated_px > search.max_saturated_px)
    return none("over-exposed: " + std::to_string(spot.saturated_px) + " saturated pixels at the spot (at most " +
                std::to_string(search.max_saturated_px) + ")");

  // Weights above a tenth of the peak: keeps the noise floor out of the
  // centroid without biasing a symmetric spot.
  const double floor = 0.1 * k.peaks[best];
  double sw = 0, su = 0, sv = 0;
  for (int r = p.y - rw; r <= p.y + rw; ++r)
    for (int c = p.x - rw; c <= p.x + rw; ++c) {
      const double w = std::max(0.0, contrast.at<std::uint8_t>(r, c) - floor);
      sw += w, su += w * c, sv += w * r;
    }
  if (!(sw > 0)) return none("no spot: the centre window holds no contrast");
  spot.pixel_px = Eigen::Vector2d(su / sw, sv / sw);
  if (search.centre_clipped_from_ring && spot.saturated_px > 0) {
    // Whatever the method: a Gaussian through a clipped core is the wrong
    // model, and the filled plateau's centroid is biased by its rim.
    // (A glint or a lamp that clips beside an unclipped spot: the method's centre.)
    const ClippedCentre centre =
        centre_clipped_spot(p, rw, saturation_source, saturation_level, signed_at, k.peaks[best], spot.pixel_px);
    if (centre.core_clips) {
      if (!centre.centre) return none(centre.reason);
      spot.pixel_px = *centre.centre;
      return {spot, ""};
    }
  }
  if (o.method == SpotCentreMethod::gaussian_fit &&
      !(search.centre_clipped_from_ring
            ? gaussian_refine_wide(spot, p, rw, saturation_source, saturation_level, signed_at)
            : gaussian_refine(spot, p, rw, saturation_source, saturation_level, signed_at)))
    return none("the Gaussian fit of the spot failed");
  return {spot, ""};
}

}  // namespace detail

LaserChannel laser_channel(double wavelength_nm) {
  if (!std::isfinite(wavelength_nm) || wavelength_nm <= 0)
    throw std::invalid_argument("laser spot: the laser's wavelength must be a positive number of nm");
  if (wavelength_nm < 490.0) return LaserChannel::blue;
  if (wavelength_nm < 575.0) return LaserChannel::green;
  return LaserChannel::red;
}

const char* to_string(LaserChannel channel) {
  switch (channel) {
    case LaserChannel::blue: return "blue";
    case LaserChannel::green: return "green";
    case LaserChannel::red: return "red";
  }
  return "?";
}

LaserSpotResult locate_laser_spot(const cv::Mat& laser_on, const cv::Mat& laser_off, const LaserSpotOptions& options) {
  check_image(laser_on, "laser-on");
  check_image(laser_off, "laser-off");
  if (laser_on.size() != laser_off.size())
    throw std::invalid_argument("laser spot: laser-on and laser-off images differ in size");
  if (laser_on.type() != laser_off.type())
    throw std::invalid_argument("laser spot: one of the laser-on and laser-off images is grey, the other colour");
  if (laser_on.channels() == 3) return detail::locate_colour_pair(laser_on, laser_off, options);
  // 8-bit saturating difference: the negative part is noise and never counts.
  cv::Mat contrast;
  cv::subtract(laser_on, laser_off, contrast);
  const auto signed_at = [&](int r, int c) {
    return double(laser_on.at<std::uint8_t>(r, c)) - double(laser_off.at<std::uint8_t>(r, c));
  };
  detail::ContrastSearch search;
  search.min_contrast = options.min_contrast_grey;
  search.max_saturated_px = options.max_saturated_px;
  return detail::spot_from_contrast(contrast, laser_on, options.saturation_grey, signed_at, options, search);
}

LaserSpotResult locate_laser_spot_single(const cv::Mat& image, const std::vector<TagDetection>& tags,
                                         const LaserSpotOptions& options) {
  check_image(image, "input");
  if (image.channels() == 3) return detail::locate_colour_single(image, options);
  if (options.background_radius_px < 1) throw std::invalid_argument("laser spot: background_radius_px must be >= 1");
  // Background: the grey opening (removes anything smaller than the square),
  // then dilated by the same square so that thin bright structure the opening
  // removed (the tip of a plate corner, an edge) is covered by the bright
  // surface next to it. The spot is what stands above that.
  const int k = 2 * options.background_radius_px + 1;
  const cv::Mat square = cv::getStructuringElement(cv::MORPH_RECT, {k, k});
  cv::Mat background;
  cv::morphologyEx(image, background, cv::MORPH_OPEN, square);
  cv::dilate(background, background, square);
  cv::Mat contrast;
  cv::subtract(image, background, contrast);
  cv::Mat masked(image.size(), CV_8UC1, cv::Scalar(0));
  for (const auto& tag : tags) {
    std::vector<cv::Point> polygon;
    for (const auto& c : tag.corners_px) {
      const Eigen::Vector2d q = tag.centre_px + options.tag_mask_scale * (c - tag.centre_px);
      polygon.emplace_back(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
    }
    cv::fillConvexPoly(masked, polygon, cv::Scalar(255));
  }
  contrast.setTo(0, masked);
  const auto signed_at = [&](int r, int c) {
    return masked.at<std::uint8_t>(r, c)
               ? 0.0
               : double(image.at<std::uint8_t>(r, c)) - double(background.at<std::uint8_t>(r, c));
  };
  detail::ContrastSearch search;
  search.min_contrast = options.min_contrast_grey;
  search.max_saturated_px = options.max_saturated_px;
  return detail::spot_from_contrast(contrast, image, options.saturation_grey, signed_at, options, search);
}

std::optional<LaserSpotDetection> find_laser_spot(const cv::Mat& laser_on, const cv::Mat& laser_off,
                                                  const LaserSpotOptions& options) {
  return locate_laser_spot(laser_on, laser_off, options).spot;
}

std::optional<LaserSpotDetection> find_laser_spot_single(const cv::Mat& image, const std::vector<TagDetection>& tags,
                                                         const LaserSpotOptions& options) {
  return locate_laser_spot_single(image, tags, options).spot;
}

}  // namespace pointcal::vision
