#include "pointcal/vision/tag_detector.hpp"

#include <algorithm>
#include <map>
#include <set>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

namespace pointcal::vision {

struct TagDetector::Impl {
  apriltag_detector_t* detector = nullptr;
  apriltag_family_t* family = nullptr;
  std::set<int> accepted_ids;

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
  if (image.channels() == 1)
    grey = image;  // any row stride: libapriltag takes it
  else if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4)
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  else
    throw std::invalid_argument("tag detector: image must have 1, 3 or 4 channels");

  // A view of the cv::Mat's pixels: libapriltag only reads them.
  image_u8_t view{grey.cols, grey.rows, static_cast<int32_t>(grey.step[0]), grey.data};
  zarray_t* found = apriltag_detector_detect(impl_->detector, &view);

  std::vector<TagDetection> accepted;
  std::map<int, int> count_by_id;
  auto reject = [&](int id, std::string reason) {
    if (rejected) rejected->push_back({id, std::move(reason)});
  };
  const double margin = options_.border_margin_px;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* det = nullptr;
    zarray_get(found, i, &det);
    if (!impl_->accepted_ids.count(det->id)) {
      reject(det->id, "id not on the fixture");
      continue;
    }
    if (det->hamming != 0) {
      reject(det->id, "hamming distance " + std::to_string(det->hamming));
      continue;
    }
    if (det->decision_margin < options_.min_decision_margin) {
      reject(det->id, "decision margin " + std::to_string(det->decision_margin) + " below " +
                          std::to_string(options_.min_decision_margin));
      continue;
    }
    TagDetection tag;
    tag.id = det->id;
    tag.decision_margin = det->decision_margin;
    bool near_border = false;
    for (int k = 0; k < 4; ++k) {
      // libapriltag puts (0.5, 0.5) at the centre of the top-left pixel.
      tag.corners_px[k] = Eigen::Vector2d(det->p[k][0] - 0.5, det->p[k][1] - 0.5);
      const auto& c = tag.corners_px[k];
      if (c.x() < margin - 0.5 || c.y() < margin - 0.5 || c.x() > grey.cols - 0.5 - margin ||
          c.y() > grey.rows - 0.5 - margin)
        near_border = true;
    }
    tag.centre_px = Eigen::Vector2d(det->c[0] - 0.5, det->c[1] - 0.5);
    if (near_border) {
      reject(det->id, "touches the image border");
      continue;
    }
    ++count_by_id[tag.id];
    accepted.push_back(tag);
  }
  apriltag_detections_destroy(found);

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
