#pragma once
/// A fault a session met, as its record carries it (`alignment.faults`, an
/// optional extension of CONTRACT.md §5): the kind's string and what exactly
/// happened. The session's fault log and the devices' refusals are the
/// servo's (`servo/faults.hpp`); the vocabulary is here, with the data.

#include <map>
#include <string>
#include <vector>

namespace pointcal::records {

/// The kinds a session reports (the file carries the string).
namespace fault_kind {
inline constexpr const char* move_refused = "move_refused";          ///< the arm refused a move (DeviceRefusal)
inline constexpr const char* move_stopped_short = "move_stopped_short";  ///< settled farther than the arrival tolerance from the target
inline constexpr const char* frame_lost = "frame_lost";              ///< the camera delivered no frame (DeviceRefusal)
inline constexpr const char* psd_dropout = "psd_dropout";            ///< a PSD dark in one reading, lit in the others
inline constexpr const char* psd_spike = "psd_spike";                ///< one reading far from the others of the same pose
inline constexpr const char* psd_unstable = "psd_unstable";          ///< three readings, no two agreeing
inline constexpr const char* tag_missing = "tag_missing";            ///< a tag the pose puts well inside the image was not detected
inline constexpr const char* tag_rejected = "tag_rejected";          ///< a detected tag refused by the pose fit (or not on the fixture)
inline constexpr const char* spot_not_found = "spot_not_found";      ///< no single laser spot in a frame pair (none, or a rival)
}  // namespace fault_kind

/// One fault: its kind (fault_kind) and what exactly happened.
struct FaultEvent {
  std::string kind;
  std::string message;
};

/// Counts by kind.
std::map<std::string, int> count_faults(const std::vector<FaultEvent>& faults);

}  // namespace pointcal::records
