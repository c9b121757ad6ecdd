#include "pointcal/app/simulation_job.hpp"

#include <algorithm>
#include <cstdio>
#include <optional>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/servo/observability_planner.hpp"
#include "pointcal/app/session_options.hpp"
#include "pointcal/app/session_resume.hpp"
#include "pointcal/datasets/atomic_file.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/yaml_node.hpp"
#include "pointcal/sim/world.hpp"

namespace pointcal::app {
namespace {

// The servo's record sink on a durable dataset: images go to images/ before
// the record or frame that names them (DatasetWriter requires that order).
class DatasetSink : public servo::RecordSink {
 public:
  DatasetSink(datasets::DatasetWriter writer, bool save_images, int frames = 0, int record_images = 0)
      : writer_(std::move(writer)), save_images_(save_images), frame_count_(frames), record_image_count_(record_images) {}

  void append(const records::Record& record) override { writer_.append(record); }
  void set_fixture_estimate(const Eigen::Isometry3d& T_base_fixture) { writer_.set_fixture_estimate(T_base_fixture); }

  void append_frame(const cv::Mat& image, records::CameraFrame frame) override {
    if (!save_images_) return;
    char name[32];
    std::snprintf(name, sizeof name, "images/f%04d.png", frame_count_++);
    write_image(image, name);
    frame.image = name;
    writer_.append_frame(frame);
  }

  std::string save_record_image(const cv::Mat& image, int record_id) override {
    char name[48];
    std::snprintf(name, sizeof name, "images/r%04d_%d.png", record_id, record_image_count_++);
    write_image(image, name);
    return name;
  }

  bool wants_images() const override { return save_images_; }
  const datasets::DatasetWriter& writer() const { return writer_; }

 private:
  void write_image(const cv::Mat& image, const std::string& relative) {
    const auto path = writer_.directory() / relative;
    std::filesystem::create_directories(path.parent_path());
    if (!cv::imwrite(path.string(), image)) throw std::runtime_error(path.string() + ": could not write the image");
  }

  datasets::DatasetWriter writer_;
  bool save_images_;
  int frame_count_;
  int record_image_count_;
};

// Beside dataset.yaml: the seed of the simulated session, so that a resume
// with another seed (another world) is refused.
constexpr const char* kSessionFile = "simulation.yaml";

void check_session_seed(const std::filesystem::path& dir, std::uint64_t seed) {
  const auto file = dir / kSessionFile;
  if (!std::filesystem::exists(file)) return;  // recorded before the file existed: trust the caller
  const datasets::YamlNode root = datasets::YamlNode::load_file(file);
  const datasets::YamlNode recorded = root["seed"];
  if (recorded.as_string() != std::to_string(seed))
    recorded.fail("cannot resume: the session was recorded with seed " + recorded.as_string() + ", not " +
                  std::to_string(seed) + " (pass --seed " + recorded.as_string() + ")");
}

}  // namespace

datasets::Dataset dataset_header_of(const sim::Scenario& scenario) {
  datasets::Dataset header;
  header.robot = scenario.robot;
  header.laser = scenario.laser;
  header.camera = scenario.camera;
  header.fixture = scenario.fixture;
  header.noise = scenario.noise;
  return header;
}

servo::SessionOptions session_options_from_scenario(const sim::Scenario& scenario) {
  return session_options_from_plan(scenario.session, scenario.noise);
}

SimulationJob run_simulation_job(const sim::Scenario& scenario, const std::filesystem::path& out_dir,
                                 const SimulationJobOptions& options) {
  // What the session cannot run without is the scenario's fault: say so
  // before anything is written (it would record an empty dataset, then fail).
  if (scenario.fixture.tags.empty()) {
    throw datasets::FileError(scenario.file, "fixture.tags",
                              "expected at least one tag: the simulated session finds the fixture by its tags");
  }
  servo::SessionOptions session_options = session_options_from_scenario(scenario);
  int planned = 0;  // as the planner counts: a target not listed gets the default
  for (const auto& target : scenario.fixture.targets) {
    const auto& listed = session_options.plan.poses_per_target;
    const auto found = listed.find(target.id);
    planned += found != listed.end() ? found->second : session_options.plan.default_poses_per_target;
  }
  if (planned == 0) {
    throw datasets::FileError(scenario.file, "session.poses_per_target",
                              "expected at least one pose to align (every count is 0)");
  }
  if (!options.resume) datasets::check_output_directory(out_dir);  // before the world is built
  datasets::Dataset header = dataset_header_of(scenario);
  const std::unique_ptr<sim::World> world = sim::make_world(scenario);
  // The ground truth is the joint offsets of the nominal arm; a scenario whose
  // arm is another table (truth.robot) has none in that form, and writing its
  // theta deltas as one would make the report compare against a false truth.
  if (!scenario.truth.robot)
    header.ground_truth = datasets::GroundTruth{world->truth().joint_offsets_rad, world->truth().T_base_fixture};

  std::optional<DatasetSink> sink;
  SimulationJob job;
  if (options.resume) {
    datasets::DatasetWriter writer = datasets::DatasetWriter::resume(out_dir);
    const auto& recorded = writer.dataset();
    const ResumePoint point = resume_point(recorded, header, out_dir);
    const std::string file = (out_dir / "dataset.yaml").string();
    const bool same_truth =
        header.ground_truth ? recorded.ground_truth &&
                                  recorded.ground_truth->joint_offsets_rad.isApprox(header.ground_truth->joint_offsets_rad, 0.0) &&
                                  recorded.ground_truth->T_base_fixture.isApprox(header.ground_truth->T_base_fixture, 0.0)
                            : !recorded.ground_truth.has_value();
    if (!same_truth)
      throw std::invalid_argument(file + ": cannot resume: its ground_truth is not this scenario's (" + scenario.file +
                                  ")");
    check_session_seed(out_dir, scenario.seed);
    apply_resume(point, session_options);
    job.records_before = static_cast<int>(recorded.records.size());
    sink.emplace(std::move(writer), options.save_images, point.frames, point.record_images);
  } else {
    sink.emplace(datasets::DatasetWriter::create(out_dir, header, options.overwrite), options.save_images);
    datasets::write_file_atomically(out_dir / kSessionFile, "format: pointcal-simulation\nseed: " +
                                                                std::to_string(scenario.seed) + "\n");
  }

  servo::CellModel model{scenario.robot, scenario.laser, scenario.camera, scenario.fixture};
  servo::Session session(model, session_options);
  job.dataset_dir = out_dir;
  job.summary = session.run(servo::Devices{world->arm(), world->psds(), world->camera(), world->laser()}, *sink,
                            options.progress);
  job.injected_faults = world->injected_faults();
  if (job.summary.fixture_found) sink->set_fixture_estimate(job.summary.T_base_fixture);
  job.records = static_cast<int>(sink->writer().dataset().records.size());
  if (!job.summary.fixture_found) {
    throw std::runtime_error(scenario.file + ": the camera never found the fixture: " + job.summary.fixture_message);
  }
  if (job.summary.planned == 0) throw std::runtime_error(scenario.file + ": " + servo::no_pose_planned(job.summary));
  return job;
}

}  // namespace pointcal::app
