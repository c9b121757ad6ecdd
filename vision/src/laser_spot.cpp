#include "pointcal/vision/laser_spot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <stdexcept>

#include <ceres/ceres.h>
#include <opencv2/imgproc.hpp>

namespace pointcal::vision {

namespace {

void check_grey(const cv::Mat& image, const char* what) {
  if (image.empty()) throw std::invalid_argument(std::string("laser spot: ") + what + " image is empty");
  if (image.type() != CV_8UC1)
    throw std::invalid_argument(std::string("laser spot: ") + what + " image must be 8-bit, one channel");
}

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

/// Signed contrast of one pixel, for the Gaussian fit (which needs the
/// noise below the background too, not the clipped 8-bit contrast).
using SignedContrast = std::function<double(int row, int col)>;

/// Finds and centres the spot in a contrast image (8-bit, the positive part
/// of the contrast: every threshold and the centroid's weights are positive,
/// so clipping at 0 changes nothing they see). `raw` is the image whose
/// saturation is checked.
std::optional<LaserSpotDetection> spot_from_contrast(const cv::Mat& contrast, const cv::Mat& raw,
                                                     const SignedContrast& signed_at, const LaserSpotOptions& o) {
  // Candidates: connected regions above half the detection threshold, all
  // inside the bounding box of the mask; searching and labelling only that
  // box gives the same regions and peaks as the whole image at a fraction of
  // the cost (one spot: a few dozen pixels instead of a megapixel).
  const cv::Mat full_mask = contrast >= 0.5 * o.min_contrast_grey;
  const cv::Rect roi = cv::boundingRect(full_mask);
  if (roi.empty()) return std::nullopt;
  const cv::Mat mask = full_mask(roi);
  const cv::Mat c8 = contrast(roi);
  double peak = 0;
  cv::minMaxLoc(c8, nullptr, &peak);
  if (peak < o.min_contrast_grey) return std::nullopt;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  // Each region's peak, searched in its bounding box only (roi coordinates).
  std::vector<double> peaks(n, 0.0);
  std::vector<cv::Point> peak_at(n);
  for (int i = 1; i < n; ++i) {
    const cv::Rect box(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
                       stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT));
    cv::Point at;
    cv::minMaxLoc(c8(box), nullptr, &peaks[i], nullptr, &at, labels(box) == i);
    peak_at[i] = at + box.tl();
  }
  int best = -1;
  for (int i = 1; i < n; ++i)
    if (peaks[i] >= o.min_contrast_grey && (best < 0 || peaks[i] > peaks[best])) best = i;
  if (best < 0) return std::nullopt;
  for (int i = 1; i < n; ++i)
    if (i != best && peaks[i] >= o.min_contrast_grey && peaks[i] >= o.rival_fraction * peaks[best])
      return std::nullopt;  // two spots (or a spot and a glint): refuse to guess

  LaserSpotDetection spot;
  spot.peak_contrast_grey = peaks[best];
  const int x0 = stats.at<int>(best, cv::CC_STAT_LEFT), y0 = stats.at<int>(best, cv::CC_STAT_TOP);
  const int bw = stats.at<int>(best, cv::CC_STAT_WIDTH), bh = stats.at<int>(best, cv::CC_STAT_HEIGHT);
  for (int r = y0; r < y0 + bh; ++r)
    for (int c = x0; c < x0 + bw; ++c)
      if (labels.at<int>(r, c) == best && c8.at<std::uint8_t>(r, c) >= 0.5 * peaks[best]) ++spot.area_px;
  if (spot.area_px < o.min_area_px || spot.area_px > o.max_area_px) return std::nullopt;

  // From here on, whole-image coordinates.
  const cv::Point p = peak_at[best] + roi.tl();
  const int rw = o.window_radius_px;
  if (p.x - rw < 0 || p.y - rw < 0 || p.x + rw >= contrast.cols || p.y + rw >= contrast.rows)
    return std::nullopt;  // a spot cut by the image border has a biased centre
  for (int r = p.y - rw; r <= p.y + rw; ++r)
    for (int c = p.x - rw; c <= p.x + rw; ++c)
      if (raw.at<std::uint8_t>(r, c) >= o.saturation_grey) ++spot.saturated_px;
  if (spot.saturated_px > o.max_saturated_px) return std::nullopt;

  // Weights above a tenth of the peak: keeps the noise floor out of the
  // centroid without biasing a symmetric spot.
  const double floor = 0.1 * peaks[best];
  double sw = 0, su = 0, sv = 0;
  for (int r = p.y - rw; r <= p.y + rw; ++r)
    for (int c = p.x - rw; c <= p.x + rw; ++c) {
      const double w = std::max(0.0, contrast.at<std::uint8_t>(r, c) - floor);
      sw += w, su += w * c, sv += w * r;
    }
  if (!(sw > 0)) return std::nullopt;
  spot.pixel_px = Eigen::Vector2d(su / sw, sv / sw);

  if (o.method == SpotCentreMethod::gaussian_fit) {
    double params[5] = {spot.pixel_px.x(), spot.pixel_px.y(), peaks[best], std::log(1.0), 0.0};
    ceres::Problem problem;
    int used = 0;
    for (int r = p.y - rw; r <= p.y + rw; ++r)
      for (int c = p.x - rw; c <= p.x + rw; ++c) {
        if (raw.at<std::uint8_t>(r, c) >= o.saturation_grey) continue;  // clipped: not Gaussian
        problem.AddResidualBlock(GaussianSpotError::Create(c, r, signed_at(r, c)), nullptr, params);
        ++used;
      }
    if (used < 8) return std::nullopt;
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_QR;
    options.max_num_iterations = 50;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    const Eigen::Vector2d fitted(params[0], params[1]);
    if (!summary.IsSolutionUsable() || !fitted.allFinite() || (fitted - spot.pixel_px).norm() > rw)
      return std::nullopt;
    spot.pixel_px = fitted;
  }
  return spot;
}

}  // namespace

std::optional<LaserSpotDetection> find_laser_spot(const cv::Mat& laser_on, const cv::Mat& laser_off,
                                                  const LaserSpotOptions& options) {
  check_grey(laser_on, "laser-on");
  check_grey(laser_off, "laser-off");
  if (laser_on.size() != laser_off.size())
    throw std::invalid_argument("laser spot: laser-on and laser-off images differ in size");
  // 8-bit saturating difference: the negative part is noise and never counts.
  cv::Mat contrast;
  cv::subtract(laser_on, laser_off, contrast);
  const auto signed_at = [&](int r, int c) {
    return double(laser_on.at<std::uint8_t>(r, c)) - double(laser_off.at<std::uint8_t>(r, c));
  };
  return spot_from_contrast(contrast, laser_on, signed_at, options);
}

std::optional<LaserSpotDetection> find_laser_spot_single(const cv::Mat& image, const std::vector<TagDetection>& tags,
                                                         const LaserSpotOptions& options) {
  check_grey(image, "input");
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
  return spot_from_contrast(contrast, image, signed_at, options);
}

}  // namespace pointcal::vision
