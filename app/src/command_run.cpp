// `pointcal run --cell FILE --out DIR [--dry-run]`: the calibration session
// (`--resume DIR` instead of `--out DIR` continues an interrupted one)
// on a real cell (drivers/, docs/protocols/cell.md). --dry-run connects every
// driver, reads everything once, prints what it sees and moves nothing.
// A device failure stops the session: the robot holds where it is, the
// records made so far stay in DIR/dataset.yaml, and the error is one line.
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <yaml-cpp/yaml.h>

#include "pointcal/app/command_registry.hpp"
#include "pointcal/app/session_options.hpp"
#include "pointcal/app/session_resume.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/drivers/cell_file.hpp"
#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/drivers/egm_robot.hpp"
#include "pointcal/drivers/tcp_robot.hpp"
#include "pointcal/servo/session.hpp"

namespace pointcal::app {
namespace {

// Records and their images straight into the durable dataset.
class CellDatasetSink final : public servo::RecordSink {
 public:
  explicit CellDatasetSink(datasets::DatasetWriter writer, int record_images = 0)
      : writer_(std::move(writer)), images_(record_images) {}
  void append(const records::Record& record) override { writer_.append(record); }
  void append_frame(const cv::Mat&, records::CameraFrame) override {}
  std::string save_record_image(const cv::Mat& image, int record_id) override {
    char name[48];
    std::snprintf(name, sizeof name, "images/r%04d_%d.png", record_id, images_++);
    const auto path = writer_.directory() / name;
    std::filesystem::create_directories(path.parent_path());
    if (!cv::imwrite(path.string(), image)) throw std::runtime_error(path.string() + ": could not write the image");
    return name;
  }
  std::size_t records() const { return writer_.dataset().records.size(); }

 private:
  datasets::DatasetWriter writer_;
  int images_;
};

int dry_run(const drivers::CellConfig& cell) {
  drivers::CellDevices d = drivers::open_cell(cell);
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "cell" << YAML::Value;
  datasets::emit_string(out, cell.file);
  out << YAML::Key << "robot" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "joints" << YAML::Value << YAML::Flow;
  datasets::emit_doubles(out, d.arm->read_joints());
  if (auto* egm = dynamic_cast<drivers::EgmRobot*>(d.arm.get())) {
    const drivers::EgmControllerState s = egm->state();
    out << YAML::Key << "driver" << YAML::Value << "egm";
    out << YAML::Key << "motors" << YAML::Value;
    datasets::emit_string(out, drivers::egm::to_string(s.motors));
    out << YAML::Key << "egm_state" << YAML::Value;
    datasets::emit_string(out, drivers::egm::to_string(s.mci));
    out << YAML::Key << "rapid" << YAML::Value;
    datasets::emit_string(out, drivers::egm::to_string(s.rapid));
  } else if (auto* tcp = dynamic_cast<drivers::TcpRobot*>(d.arm.get())) {
    const drivers::TcpRobotState s = tcp->state();
    out << YAML::Key << "driver" << YAML::Value << "tcp";
    out << YAML::Key << "server" << YAML::Value;
    datasets::emit_string(out, tcp->server_name());
    out << YAML::Key << "state" << YAML::Value;
    datasets::emit_string(out, s.word + (s.detail.empty() ? "" : " " + s.detail));
  }
  out << YAML::EndMap;
  out << YAML::Key << "psds" << YAML::Value << YAML::BeginMap;
  for (const auto& [id, reading] : d.psds->read()) {
    out << YAML::Key;
    datasets::emit_string(out, id);
    out << YAML::Value;
    if (reading) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "x" << YAML::Value;
      datasets::emit_double(out, reading->x_mm);
      out << YAML::Key << "y" << YAML::Value;
      datasets::emit_double(out, reading->y_mm);
      out << YAML::Key << "intensity" << YAML::Value;
      datasets::emit_double(out, reading->intensity);
      out << YAML::EndMap;
    } else {
      out << "not lit";
    }
  }
  out << YAML::EndMap;
  const cv::Mat frame = d.camera->grab();
  out << YAML::Key << "camera" << YAML::Value << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "width" << YAML::Value << frame.cols << YAML::Key << "height" << YAML::Value << frame.rows;
  out << YAML::Key << "mean_grey" << YAML::Value;
  datasets::emit_double(out, cv::mean(frame)[0]);
  out << YAML::EndMap;
  out << YAML::Key << "laser" << YAML::Value;
  datasets::emit_string(out, d.laser->is_on() ? "on" : "off");
  out << YAML::Key << "moved" << YAML::Value << false;
  out << YAML::EndMap;
  std::cout << out.c_str() << "\n";
  return 0;
}

int full_run(const drivers::CellConfig& cell, const std::filesystem::path& out_dir, bool overwrite, bool resume) {
  datasets::Dataset header;
  header.robot = cell.model.robot;
  header.laser = cell.model.laser;
  header.camera = cell.model.camera;
  header.fixture = cell.model.fixture;
  header.noise = cell.noise;
  // Planned as `pointcal simulate` plans (the same session keys and planner).
  servo::SessionOptions options = session_options_from_plan(cell.session, cell.noise);
  std::optional<CellDatasetSink> resumed;
  if (resume) {
    datasets::DatasetWriter writer = datasets::DatasetWriter::resume(out_dir);
    const ResumePoint point = resume_point(writer.dataset(), header, out_dir);
    apply_resume(point, options);
    std::cerr << "resuming: " << writer.dataset().records.size() << " records, " << point.recorded_poses.size()
              << " planned poses done\n";
    resumed.emplace(std::move(writer), point.record_images);
  }
  servo::Session session(cell.model, options);

  drivers::CellDevices d = drivers::open_cell(cell);
  CellDatasetSink sink = resumed ? std::move(*resumed) : CellDatasetSink(datasets::DatasetWriter::create(out_dir, header, overwrite));
  try {
    const servo::SessionSummary summary = session.run(
        servo::Devices{*d.arm, *d.psds, *d.camera, *d.laser}, sink, [](const servo::PoseProgress& p) {
          std::cerr << "pose " << p.pose_index + 1 << "/" << p.pose_count << " " << p.target << " " << p.stage
                    << " it " << p.iterations << " residual "
                    << (p.residual_mm ? std::to_string(*p.residual_mm) + " mm" : std::string("n/a"))
                    << (p.message.empty() ? "" : " (" + p.message + ")") << "\n";
        });
    if (summary.fixture_found && summary.planned == 0) throw std::runtime_error(servo::no_pose_planned(summary));
    for (const auto& m : summary.plan_messages) std::cout << "  plan: " << m << "\n";
    std::cout << "aligned " << summary.aligned << " of " << summary.planned << " poses, " << summary.moves
              << " moves; dataset " << (out_dir / "dataset.yaml").string() << "\n";
    if (summary.skipped) std::cout << "  " << summary.skipped << " planned poses already recorded were skipped\n";
    for (const auto& [kind, n] : records::count_faults(summary.faults)) std::cout << "  fault " << kind << ": " << n << "\n";
    for (const auto& pose : summary.poses) {
      if (pose.result != servo::PoseResult::aligned) {
        std::cout << "  pose " << pose.pose_index + 1 << " (" << pose.target << "): " << pose.message << "\n";
      }
    }
    return summary.fixture_found ? 0 : 1;
  } catch (const drivers::DriverError& e) {
    // Every driver holds the robot where it is on failure; keep what is recorded.
    try {
      d.laser->set_on(false);
    } catch (const std::exception&) {
    }
    throw std::runtime_error(std::string(e.what()) + "; session stopped, " + std::to_string(sink.records()) +
                             " records kept in " + (out_dir / "dataset.yaml").string());
  }
}

const RegisterCommand registration{"run", 25, [](CLI::App& app) {
  auto* cmd = app.add_subcommand("run",
                                 "Run the calibration session on a real cell: the drivers and addresses of a cell file\n"
                                 "(docs/protocols/cell.md), recording a dataset into --out.");
  auto cell_file = std::make_shared<std::string>();
  auto out_dir = std::make_shared<std::string>();
  auto dry = std::make_shared<bool>(false);
  auto overwrite = std::make_shared<bool>(false);
  auto resume_dir = std::make_shared<std::string>();
  cmd->add_option("--cell", *cell_file, "Cell file (YAML): model sections, session plan, drivers")->required();
  cmd->add_option("--out", *out_dir, "Output dataset directory (required unless --dry-run)");
  cmd->add_flag("--dry-run", *dry, "Connect, read every device once, print what it sees; move nothing");
  cmd->add_flag("--overwrite", *overwrite, "Replace an existing dataset in --out");
  cmd->add_option("--resume", *resume_dir,
                  "Continue the interrupted session recorded in this directory (same cell file): the planned\n"
                  "poses it holds are skipped, the rest are appended");
  return std::function<int()>([cell_file, out_dir, dry, overwrite, resume_dir]() {
    const drivers::CellConfig cell = drivers::load_cell_file(*cell_file);
    if (*dry) return dry_run(cell);
    if (!out_dir->empty() && !resume_dir->empty())
      throw std::invalid_argument("run: give one of --out DIR (a new session) and --resume DIR, not both");
    if (!resume_dir->empty()) return full_run(cell, *resume_dir, false, true);
    if (out_dir->empty()) throw std::invalid_argument("run: --out DIR is required (or --dry-run, or --resume DIR)");
    return full_run(cell, *out_dir, *overwrite, false);
  });
}};

}  // namespace
}  // namespace pointcal::app
