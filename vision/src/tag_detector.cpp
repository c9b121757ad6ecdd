#include "pointcal/vision/tag_detector.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "pointcal/vision/tag_corner_refinement.hpp"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

namespace pointcal::vision {

struct TagDetector::Impl {
  apriltag_detector_t* detector = nullptr;
  apriltag_family_t* family = nullptr;
  std::set<int> accepted_ids;
  cv::Mat grey, smoothed;  // kept between frames: no allocation per frame

  ~Impl() {
    if (detector) apriltag_detector_destroy(detector);
    if (family) tag36h11_destroy(family);
  }
};

TagDetector::TagDetector(std::vector<int> accepted_ids, TagDetectorOptions options)
    : impl_(std::make_unique<Impl>()), options_(options) {
  if (!(options.quad_decimate >= 1.0f)) throw std::invalid_argument("tag detector: quad_decimate must be >= 1");
  if (options.nthreads < 1) throw std::invalid_argument("tag detector: nthreads must be >= 1");
  impl_->accepted_ids.insert(accepted_ids.begin(), accepted_ids.end());
  impl_->family = tag36h11_create();
  impl_->detector = apriltag_detector_create();
  // Only exact codes are accepted, so no bit correction table is needed.
  apriltag_detector_add_family_bits(impl_->detector, impl_->family, 0);
  impl_->detector->quad_decimate = options.quad_decimate;
  impl_->detector->quad_sigma = options.quad_sigma;
  impl_->detector->refine_edges = options.refine_edges;
  impl_->detector->decode_sharpening = options.decode_sharpening;
  impl_->detector->nthreads = options.nthreads;
}

namespace {

/// One libapriltag detection, in OpenCV's pixel convention and whole-image coordinates.
struct Found {
  int id = 0;
  int hamming = 0;
  double decision_margin = 0;
  std::array<Eigen::Vector2d, 4> corners_px;
  Eigen::Vector2d centre_px;
};

/// Runs `detector` on `image` (a view; libapriltag only reads it) whose
/// top-left pixel is `origin` in the whole image.
std::vector<Found> run_detector(apriltag_detector_t* detector, const cv::Mat& image, cv::Point origin) {
  image_u8_t view{image.cols, image.rows, static_cast<int32_t>(image.step[0]), image.data};
  zarray_t* detections = apriltag_detector_detect(detector, &view);
  std::vector<Found> out(static_cast<std::size_t>(zarray_size(detections)));
  // libapriltag puts (0.5, 0.5) at the centre of the top-left pixel.
  const Eigen::Vector2d shift(origin.x - 0.5, origin.y - 0.5);
  for (int i = 0; i < zarray_size(detections); ++i) {
    apriltag_detection_t* det = nullptr;
    zarray_get(detections, i, &det);
    Found& f = out[static_cast<std::size_t>(i)];
    f.id = det->id;
    f.hamming = det->hamming;
    f.decision_margin = det->decision_margin;
    for (int k = 0; k < 4; ++k) f.corners_px[k] = Eigen::Vector2d(det->p[k][0], det->p[k][1]) + shift;
    f.centre_px = Eigen::Vector2d(det->c[0], det->c[1]) + shift;
  }
  apriltag_detections_destroy(detections);
  return out;
}

std::vector<int> fixture_tag_ids(const kinematics::Fixture& fixture) {
  std::vector<int> ids;
  for (const auto& tag : fixture.tags) {
    if (tag.family != "tag36h11")
      throw std::invalid_argument("tag detector: fixture tag " + std::to_string(tag.id) + " has family '" +
                                  tag.family + "', only tag36h11 is supported");
    ids.push_back(tag.id);
  }
  return ids;
}
}  // namespace

TagDetector::TagDetector(const kinematics::Fixture& fixture, TagDetectorOptions options)
    : TagDetector(fixture_tag_ids(fixture), options) {}

TagDetector::~TagDetector() = default;
TagDetector::TagDetector(TagDetector&&) noexcept = default;
TagDetector& TagDetector::operator=(TagDetector&&) noexcept = default;

std::vector<TagDetection> TagDetector::detect(const cv::Mat& image, std::vector<TagRejection>* rejected) {
  if (image.empty()) throw std::invalid_argument("tag detector: empty image");
  if (image.depth() != CV_8U)
    throw std::invalid_argument("tag detector: image must be 8-bit, got OpenCV depth " + std::to_string(image.depth()));
  cv::Mat grey;
  if (image.channels() == 1) {
    grey = image;  // any row stride: libapriltag takes it
  } else if (image.channels() == 3) {
    cv::cvtColor(image, impl_->grey, cv::COLOR_BGR2GRAY);
    grey = impl_->grey;
  } else if (image.channels() == 4) {
    cv::cvtColor(image, impl_->grey, cv::COLOR_BGRA2GRAY);
    grey = impl_->grey;
  } else {
    throw std::invalid_argument("tag detector: image must have 1, 3 or 4 channels");
  }
  // libapriltag's integer decimation keeps one pixel per block: low-pass first
  // (sigma half the factor; the 3 x 3 kernel at factor 2 is OpenCV's fast path).
  const float decimate = options_.quad_decimate;
  cv::Mat search = grey;
  if (options_.antialias && decimate >= 2.0f && decimate == std::floor(decimate)) {
    const double sigma_px = 0.5 * decimate;
    const int k = 2 * static_cast<int>(std::floor(1.5 * sigma_px)) + 1;
    cv::GaussianBlur(grey, impl_->smoothed, cv::Size(k, k), sigma_px, sigma_px, cv::BORDER_REPLICATE);
    search = impl_->smoothed;
  }

  auto reject = [&](int id, std::string reason) {
    if (rejected) rejected->push_back({id, std::move(reason)});
  };
  std::vector<Found> found = run_detector(impl_->detector, search, {0, 0});
  std::vector<TagDetection> accepted;
  std::map<int, int> count_by_id;
  const double margin = options_.border_margin_px;
  for (const auto& det : found) {
    if (!impl_->accepted_ids.count(det.id)) {
      reject(det.id, "id not on the fixture");
      continue;
    }
    if (det.hamming != 0) {
      reject(det.id, "hamming distance " + std::to_string(det.hamming));
      continue;
    }
    if (det.decision_margin < options_.min_decision_margin) {
      reject(det.id, "decision margin " + std::to_string(det.decision_margin) + " below " +
                         std::to_string(options_.min_decision_margin));
      continue;
    }
    TagDetection tag;
    tag.id = det.id;
    tag.decision_margin = det.decision_margin;
    tag.corners_px = det.corners_px;
    tag.centre_px = det.centre_px;
    if (options_.refine_corners && !refine_tag_corners(grey, tag.corners_px)) {
      reject(det.id, "its edges could not be refined on the full-resolution image");
      continue;
    }
    bool near_border = false;
    for (const auto& c : tag.corners_px)
      if (c.x() < margin - 0.5 || c.y() < margin - 0.5 || c.x() > grey.cols - 0.5 - margin ||
          c.y() > grey.rows - 0.5 - margin)
        near_border = true;
    if (near_border) {
      reject(det.id, "touches the image border");
      continue;
    }
    ++count_by_id[tag.id];
    accepted.push_back(tag);
  }

  // The same id twice: one of them is not the fixture's tag, and we cannot tell which.
  std::vector<TagDetection> unique;
  for (const auto& tag : accepted) {
    if (count_by_id[tag.id] > 1)
      reject(tag.id, "seen " + std::to_string(count_by_id[tag.id]) + " times in the image");
    else
      unique.push_back(tag);
  }
  std::sort(unique.begin(), unique.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
  return unique;
}

}  // namespace pointcal::vision
