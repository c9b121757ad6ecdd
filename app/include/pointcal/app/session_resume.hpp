#pragma once
/// Continuing an interrupted session (`pointcal simulate --resume DIR`,
/// `pointcal run --cell FILE --resume DIR`): what the dataset already holds
/// decides which planned poses are skipped and where record ids, frame and
/// image numbers continue; the dataset must have been recorded from the same
/// cell (robot, laser, camera, fixture sections equal to the new header's).

#include <filesystem>
#include <set>

#include "pointcal/datasets/dataset.hpp"
#include "pointcal/servo/session.hpp"

namespace pointcal::app {

struct ResumePoint {
  std::set<int> recorded_poses;  ///< planned pose indices that have a record
  int next_record_id = 0;        ///< one past the largest record id
  int frames = 0;                ///< camera frames already listed
  int record_images = 0;         ///< record images already listed
};

/// Reads what `recorded` (from `dir`) holds. Throws std::invalid_argument
/// naming the directory when its sections differ from `header`'s (another
/// cell), or a record has no `alignment.pose` (not written by a session that
/// can be resumed), or two records claim the same planned pose.
ResumePoint resume_point(const datasets::Dataset& recorded, const datasets::Dataset& header,
                         const std::filesystem::path& dir);

/// The session options for continuing from `point`.
void apply_resume(const ResumePoint& point, servo::SessionOptions& options);

}  // namespace pointcal::app
