#include "pointcal/vision/fixture_pose.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <ceres/ceres.h>
#include <opencv2/calib3d.hpp>

#include "pointcal/kinematics/transform.hpp"
#include "pointcal/vision/camera_geometry.hpp"
#include "pointcal/vision/pnp.hpp"
#include "pointcal/vision/reprojection_error.hpp"

namespace pointcal::vision {

const char* to_string(PoseStatus status) {
  switch (status) {
    case PoseStatus::ok: return "ok";
    case PoseStatus::ambiguous: return "ambiguous";
    case PoseStatus::inconsistent: return "inconsistent";
    case PoseStatus::no_tags: return "no_tags";
    case PoseStatus::failed: return "failed";
  }
  return "unknown";
}

namespace {

struct TagCorners {
  int id = 0;
  std::array<Eigen::Vector3d, 4> fixture_mm;
  std::array<Eigen::Vector2d, 4> image_px;
};

PointCorrespondences gather(const std::vector<TagCorners>& tags) {
  PointCorrespondences c;
  for (const auto& tag : tags)
    for (int k = 0; k < 4; ++k) {
      c.points_mm.push_back(tag.fixture_mm[k]);
      c.pixels_px.push_back(tag.image_px[k]);
    }
  return c;
}

double tag_rms_px(const CameraModel& camera, const Eigen::Isometry3d& T_camera_fixture, const TagCorners& tag) {
  double sum = 0;
  for (int k = 0; k < 4; ++k) {
    const auto pixel = project_fixture_point(camera, T_camera_fixture, tag.fixture_mm[k]);
    if (!pixel) return std::numeric_limits<double>::infinity();
    sum += (*pixel - tag.image_px[k]).squaredNorm();
  }
  return std::sqrt(sum / 4);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string format_px(double v) {
  std::ostringstream s;
  s.precision(3);
  s << v << " px";
  return s.str();
}

/// The detections of the fixture's tags with their corners (fixture mm, image px); others are rejected.
std::vector<TagCorners> fixture_tags(const kinematics::Fixture& fixture, const std::vector<TagDetection>& detections,
                                     FixturePose& result) {
  std::vector<TagCorners> tags;
  for (const auto& det : detections) {
    const auto it =
        std::find_if(fixture.tags.begin(), fixture.tags.end(), [&](const auto& t) { return t.id == det.id; });
    if (it == fixture.tags.end()) {
      result.tags_rejected.push_back({det.id, "not a tag of the fixture", 0.0});
      continue;
    }
    tags.push_back({det.id, it->corners_fixture_mm(), det.corners_px});
  }
  return tags;
}

/// The tags whose own four corners fit a square of their drawn size (px RMS within outlier_min_px); others rejected.
std::vector<TagCorners> consistent_tags(const CameraModel& camera, const std::vector<TagCorners>& tags,
                                        const FixturePoseOptions& options, FixturePose& result) {
  std::vector<TagCorners> consistent;
  for (const auto& tag : tags) {
    // IPPE is exact for a perfect square, so its closed form is enough to judge one.
    // Refine only when it is not (IPPE can fail on an exactly fronto-parallel view).
    auto fits = solve_pnp_closed_form(camera, gather({tag}));
    if (fits.empty() || fits.front().rms_px > options.outlier_min_px)
      fits = solve_pnp_refined(camera, gather({tag}), options.max_iterations);
    const double rms = fits.empty() ? std::numeric_limits<double>::infinity() : fits.front().rms_px;
    if (rms > options.outlier_min_px)
      result.tags_rejected.push_back(
          {tag.id, "its corners do not fit a square of its size (" + format_px(rms) + ")", rms});
    else
      consistent.push_back(tag);
  }
  return consistent;
}

/// Leave-one-out test: rejects (and erases) the tag that is a px outlier against the others' pose; true if one was.
bool reject_loo_outlier(const CameraModel& camera, std::vector<TagCorners>& tags, const FixturePoseOptions& options,
                        FixturePose& result) {
  std::size_t suspect = tags.size();
  double others_best = std::numeric_limits<double>::infinity(), suspect_rms = 0;
  for (std::size_t i = 0; i < tags.size(); ++i) {
    std::vector<TagCorners> others = tags;
    others.erase(others.begin() + i);
    const auto fits_without = solve_pnp_refined(camera, gather(others), options.max_iterations);
    if (fits_without.empty()) continue;
    if (fits_without.front().rms_px < others_best) {
      others_best = fits_without.front().rms_px;
      suspect = i;
      suspect_rms = tag_rms_px(camera, fits_without.front().T_camera_object, tags[i]);
    }
  }
  const double loo_threshold = std::max(options.outlier_min_px, options.outlier_factor * others_best);
  if (suspect < tags.size() && suspect_rms > loo_threshold) {
    result.tags_rejected.push_back({tags[suspect].id,
                                    "reprojection outlier against the other tags (" + format_px(suspect_rms) +
                                        " > " + format_px(loo_threshold) + ")",
                                    suspect_rms});
    result.messages.push_back("tag " + std::to_string(tags[suspect].id) + " rejected as a reprojection outlier");
    tags.erase(tags.begin() + suspect);
    return true;
  }
  return false;
}

/// The joint fit's pose (T_camera_fixture), per-tag px RMS and covariance (corner sigma given or from the residuals).
void set_joint_fit(FixturePose& result, const CameraModel& camera, const std::vector<TagCorners>& tags,
                   const std::vector<double>& rms, const PointCorrespondences& all, const PnpSolution& best,
                   const FixturePoseOptions& options) {
  result.T_camera_fixture = best.T_camera_object;
  result.reprojection_rms_px = best.rms_px;
  for (std::size_t i = 0; i < tags.size(); ++i) {
    result.tags_used.push_back(tags[i].id);
    result.tag_rms_px.push_back(rms[i]);
  }
  const int n_residuals = 2 * static_cast<int>(all.points_mm.size());
  const double sigma2 = options.corner_sigma_px
                            ? *options.corner_sigma_px * *options.corner_sigma_px
                            : best.rms_px * best.rms_px * n_residuals / std::max(1, n_residuals - 6);
  const Eigen::Matrix<double, 6, 6> information = pose_information(camera, all, best.T_camera_object);
  result.covariance = sigma2 * information.inverse();
}

/// The pose status: ambiguous for one tag (with IPPE's alternative), inconsistent if a tag disagrees, else ok.
void set_status(FixturePose& result, const std::vector<PnpSolution>& fits, const std::vector<TagCorners>& tags,
                const std::vector<double>& rms, std::size_t worst, double threshold) {
  if (tags.size() == 1) {
    // A single planar square seen under perspective has two poses that fit
    // (IPPE); which one is true cannot be decided from its corners alone.
    result.status = PoseStatus::ambiguous;
    if (fits.size() > 1) {
      result.T_camera_fixture_alternative = fits[1].T_camera_object;
      result.alternative_rms_px = fits[1].rms_px;
    }
    result.messages.push_back("one tag only: two planar pose solutions, best first");
  } else if (rms[worst] > threshold) {
    result.status = PoseStatus::inconsistent;
    result.messages.push_back("tag " + std::to_string(tags[worst].id) + " disagrees with the others (" +
                              format_px(rms[worst]) + ") and no single tag explains it");
  } else {
    result.status = PoseStatus::ok;
  }
}

/// Sorted ids for the caller; the per-tag RMS follows the same order.
void sort_tags_by_id(FixturePose& result) {
  std::vector<std::size_t> order(result.tags_used.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return result.tags_used[a] < result.tags_used[b]; });
  std::vector<int> ids;
  std::vector<double> tag_rms;
  for (auto i : order) ids.push_back(result.tags_used[i]), tag_rms.push_back(result.tag_rms_px[i]);
  result.tags_used = ids;
  result.tag_rms_px = tag_rms;
}

}  // namespace

FixturePose estimate_fixture_pose(const CameraModel& camera, const kinematics::Fixture& fixture,
                                  const std::vector<TagDetection>& detections, const FixturePoseOptions& options) {
  validate_camera(camera);
  FixturePose result;
  std::vector<TagCorners> tags = fixture_tags(fixture, detections, result);

  // A tag whose own four corners do not fit a square of its drawn size is
  // misdetected (occluded, cut, wrong size on the drawing): drop it first.
  tags = consistent_tags(camera, tags, options, result);
  if (tags.empty()) {
    result.status = PoseStatus::no_tags;
    result.messages.push_back("no fixture tag accepted");
    return result;
  }

  while (true) {
    const PointCorrespondences all = gather(tags);
    const auto fits = solve_pnp_refined(camera, all, options.max_iterations);
    if (fits.empty()) {
      result.status = PoseStatus::failed;
      result.messages.push_back("PnP found no pose in front of the camera");
      return result;
    }
    const PnpSolution& best = fits.front();
    std::vector<double> rms;
    for (const auto& tag : tags) rms.push_back(tag_rms_px(camera, best.T_camera_object, tag));
    const std::size_t worst = std::max_element(rms.begin(), rms.end()) - rms.begin();
    const double threshold = std::max(options.outlier_min_px, options.outlier_factor * median(rms));

    // A bad tag pulls the joint fit towards itself and spreads its error over
    // the good ones, so judge each tag against the pose of the others.
    if (tags.size() >= 3 && rms[worst] > options.outlier_min_px && reject_loo_outlier(camera, tags, options, result))
      continue;

    set_joint_fit(result, camera, tags, rms, all, best, options);
    set_status(result, fits, tags, rms, worst, threshold);
    sort_tags_by_id(result);
    return result;
  }
}

}  // namespace pointcal::vision
