#include "pointcal/app/session_resume.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include <yaml-cpp/yaml.h>

#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/yaml_node.hpp"

namespace pointcal::app {
namespace {

template <typename Section>
std::string text_of(const Section& section) {
  YAML::Emitter out;
  datasets::emit(out, section);
  return out.c_str();
}

}  // namespace

ResumePoint resume_point(const datasets::Dataset& recorded, const datasets::Dataset& header,
                         const std::filesystem::path& dir) {
  const std::string where = (dir / "dataset.yaml").string();
  auto differs = [&](const char* section) {
    return std::invalid_argument(where + ": cannot resume: its " + section +
                                 " section differs from this session's (recorded from another cell or scenario)");
  };
  // The header as the file would give it back (reading normalises quaternions): then equal text = same cell.
  const datasets::YamlNode written = datasets::YamlNode::from_string(datasets::dataset_to_yaml(header), where);
  if (text_of(recorded.robot) != text_of(datasets::read_robot(written["robot"]))) throw differs("robot");
  if (text_of(recorded.laser) != text_of(datasets::read_laser(written["laser"]))) throw differs("laser");
  if (text_of(recorded.fixture) != text_of(datasets::read_fixture(written["fixture"]))) throw differs("fixture");
  if (recorded.camera.has_value() != header.camera.has_value() ||
      (recorded.camera && text_of(*recorded.camera) != text_of(datasets::read_camera(written["camera"]))))
    throw differs("camera");

  ResumePoint point;
  for (std::size_t i = 0; i < recorded.records.size(); ++i) {
    const records::Record& r = recorded.records[i];
    const std::string path = where + ": records[" + std::to_string(i) + "] (id " + std::to_string(r.id) + ")";
    if (!r.alignment || !r.alignment->pose_index)
      throw std::invalid_argument(path + ": cannot resume: no alignment.pose (the planned pose it records)");
    if (!point.recorded_poses.insert(*r.alignment->pose_index).second)
      throw std::invalid_argument(path + ": cannot resume: planned pose " + std::to_string(*r.alignment->pose_index) +
                                  " is recorded twice");
    point.next_record_id = std::max(point.next_record_id, r.id + 1);
    point.record_images += static_cast<int>(r.images.size());
  }
  point.frames = static_cast<int>(recorded.frames.size());
  return point;
}

void apply_resume(const ResumePoint& point, servo::SessionOptions& options) {
  options.skip_poses = point.recorded_poses;
  options.first_record_id = point.next_record_id;
}

}  // namespace pointcal::app
