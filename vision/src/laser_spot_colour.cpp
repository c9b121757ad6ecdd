// The laser spot in colour frames (BGR): a chroma image of the laser's
// colour, the clipped white core of a bright spot filled from the ring of
// laser colour around it, then the same candidate search and centroid as the
// grey path (laser_spot_search.hpp). docs/COLOUR.md gives the method.
#include <algorithm>
#include <array>
#include <climits>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "laser_spot_search.hpp"

namespace pointcal::vision::detail {
namespace {

constexpr int kRingPx = 2;  // width of the ring around a clipped core that decides its colour

/// The laser's channel and the larger of the other two of a BGR image.
void laser_and_other(const cv::Mat& bgr, LaserChannel channel, cv::Mat& laser, cv::Mat& other) {
  std::array<cv::Mat, 3> planes;
  cv::split(bgr, planes.data());
  const int k = static_cast<int>(channel);
  laser = planes[static_cast<std::size_t>(k)];
  cv::max(planes[static_cast<std::size_t>((k + 1) % 3)], planes[static_cast<std::size_t>((k + 2) % 3)], other);
}

/// Where the laser's channel clips, chroma says nothing (a white core has
/// R = G = B = 255). Each connected clipped region takes the largest chroma
/// of the ring around it when the ring's median chroma reaches `ring_min`
/// (the laser's colour around an over-exposed spot); a neutral ring (a lamp,
/// a glint, a white edge) leaves it at its own, near-zero, chroma.
///
/// Only clipped pixels near laser chroma can be filled: the search is kept to
/// the box of the pixels whose chroma reaches `ring_min`, widened by the
/// ring (a lamp far from any laser colour is never labelled).
void fill_clipped_cores(cv::Mat& chroma, const cv::Mat& clipped, double ring_min) {
  const cv::Rect image(0, 0, chroma.cols, chroma.rows);
  cv::Rect roi = cv::boundingRect(chroma >= ring_min);
  if (roi.empty()) return;
  roi = cv::Rect(roi.x - kRingPx - 1, roi.y - kRingPx - 1, roi.width + 2 * kRingPx + 2, roi.height + 2 * kRingPx + 2) &
        image;
  roi = cv::boundingRect(clipped(roi)) + roi.tl();
  if (roi.empty()) return;
  roi = cv::Rect(roi.x - kRingPx - 1, roi.y - kRingPx - 1, roi.width + 2 * kRingPx + 2, roi.height + 2 * kRingPx + 2) &
        image;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(clipped(roi), labels, stats, centroids, 8, CV_32S);
  const cv::Mat ring_kernel = cv::getStructuringElement(cv::MORPH_RECT, {2 * kRingPx + 1, 2 * kRingPx + 1});
  std::vector<std::uint8_t> ring_values;
  for (int i = 1; i < n; ++i) {
    const cv::Rect box = cv::Rect(stats.at<int>(i, cv::CC_STAT_LEFT) - kRingPx, stats.at<int>(i, cv::CC_STAT_TOP) - kRingPx,
                                  stats.at<int>(i, cv::CC_STAT_WIDTH) + 2 * kRingPx,
                                  stats.at<int>(i, cv::CC_STAT_HEIGHT) + 2 * kRingPx) &
                         cv::Rect(0, 0, roi.width, roi.height);
    const cv::Mat core = labels(box) == i;
    cv::Mat ring;
    cv::dilate(core, ring, ring_kernel);
    ring &= ~clipped(roi)(box);
    cv::Mat c = chroma(roi)(box);
    ring_values.clear();
    for (int r = 0; r < box.height; ++r)
      for (int col = 0; col < box.width; ++col)
        if (ring.at<std::uint8_t>(r, col)) ring_values.push_back(c.at<std::uint8_t>(r, col));
    if (ring_values.empty()) continue;  // clipped up to the image's edge all round
    auto middle = ring_values.begin() + static_cast<long>(ring_values.size() / 2);
    std::nth_element(ring_values.begin(), middle, ring_values.end());
    if (*middle < ring_min) continue;
    const std::uint8_t fill = *std::max_element(ring_values.begin(), ring_values.end());
    c.setTo(fill, core & (c < fill));
  }
}

std::string describe(LaserChannel channel) {
  switch (channel) {
    case LaserChannel::red: return "red chroma (R - max(G, B))";
    case LaserChannel::green: return "green chroma (G - max(R, B))";
    case LaserChannel::blue: return "blue chroma (B - max(R, G))";
  }
  return "chroma";
}

ContrastSearch colour_search(const LaserSpotOptions& o, LaserChannel channel) {
  ContrastSearch search;
  search.min_contrast = o.min_contrast_chroma;
  search.max_saturated_px = INT_MAX;  // the clipped core is filled, not a reason to refuse
  search.window_fits_blob = true;
  search.centre_clipped_from_ring = true;
  search.roi_margin_px = 2 * o.colour_background_radius_px + 8;
  search.what = describe(channel);
  return search;
}

}  // namespace

LaserSpotResult locate_colour_pair(const cv::Mat& laser_on, const cv::Mat& laser_off, const LaserSpotOptions& o) {
  const LaserChannel channel = laser_channel(o.laser_wavelength_nm);
  // The difference holds the laser's light alone: lamps and glints, present
  // in both frames, cancel; its chroma also ignores what changed neutrally.
  cv::Mat difference, laser, other, on_laser;
  cv::subtract(laser_on, laser_off, difference);
  laser_and_other(difference, channel, laser, other);
  cv::Mat chroma;
  cv::subtract(laser, other, chroma);
  cv::extractChannel(laser_on, on_laser, static_cast<int>(channel));
  fill_clipped_cores(chroma, on_laser >= o.colour_saturation, o.min_contrast_chroma);
  const auto signed_at = [&](int r, int c) { return double(chroma.at<std::uint8_t>(r, c)); };
  return spot_from_contrast(chroma, on_laser, o.colour_saturation, signed_at, o, colour_search(o, channel));
}

LaserSpotResult locate_colour_single(const cv::Mat& image, const LaserSpotOptions& o) {
  if (o.colour_background_radius_px < 1)
    throw std::invalid_argument("laser spot: colour_background_radius_px must be >= 1");
  const LaserChannel channel = laser_channel(o.laser_wavelength_nm);
  cv::Mat laser, other, chroma;
  laser_and_other(image, channel, laser, other);
  cv::subtract(laser, other, chroma);
  fill_clipped_cores(chroma, laser >= o.colour_saturation, o.min_contrast_chroma);
  // The plate's own chroma (zero on a neutral plate) is the grey opening of
  // the chroma image, computed only around what could be a spot.
  cv::Mat contrast(chroma.size(), CV_8UC1, cv::Scalar(0));
  cv::Mat background(chroma.size(), CV_8UC1, cv::Scalar(0));
  cv::Rect roi = cv::boundingRect(chroma >= o.min_contrast_chroma);  // a spot's peak reaches this
  if (!roi.empty()) {
    const int m = 2 * o.colour_background_radius_px + 1;
    roi = cv::Rect(roi.x - m, roi.y - m, roi.width + 2 * m, roi.height + 2 * m) & cv::Rect(0, 0, chroma.cols, chroma.rows);
    const cv::Mat square = cv::getStructuringElement(cv::MORPH_RECT, {m, m});
    cv::Mat bg = background(roi);
    cv::morphologyEx(chroma(roi), bg, cv::MORPH_OPEN, square, {-1, -1}, 1, cv::BORDER_REPLICATE);
    cv::dilate(bg, bg, square, {-1, -1}, 1, cv::BORDER_REPLICATE);
    cv::Mat out = contrast(roi);
    cv::subtract(chroma(roi), bg, out);
  }
  const auto signed_at = [&](int r, int c) {
    return double(chroma.at<std::uint8_t>(r, c)) - double(background.at<std::uint8_t>(r, c));
  };
  return spot_from_contrast(contrast, laser, o.colour_saturation, signed_at, o, colour_search(o, channel));
}

}  // namespace pointcal::vision::detail
