#include "pointcal/app/calibration_job.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "pointcal/datasets/atomic_file.hpp"
#include "pointcal/datasets/calibrated_urdf.hpp"
#include "pointcal/datasets/export_formats.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "pointcal/datasets/yaml_scalars.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/solver/cross_validation.hpp"
#include "pointcal/solver/tool_accuracy.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/hand_eye.hpp"
#include "pointcal/vision/image_file.hpp"
#include "pointcal/vision/tag_detector.hpp"
#include "link_parameters_node.hpp"

namespace pointcal::app {
namespace {

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// Mean of rigid transforms: translations averaged, rotations by the
// normalised sum of sign-aligned quaternions (exact enough for poses that
// agree to a degree, which is what several views of one fixture give).
Eigen::Isometry3d mean_pose(const std::vector<Eigen::Isometry3d>& poses) {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
  const Eigen::Quaterniond q0(poses.front().linear());
  for (const auto& T : poses) {
    t += T.translation();
    Eigen::Quaterniond q(T.linear());
    if (q.dot(q0) < 0) q.coeffs() = -q.coeffs();
    q_sum += q.coeffs();
  }
  Eigen::Quaterniond q_mean;
  q_mean.coeffs() = q_sum.normalized();
  return kinematics::make_isometry(t / static_cast<double>(poses.size()), q_mean);
}

YAML::Node yaml_of(const std::vector<std::string>& list) {
  YAML::Node node(YAML::NodeType::Sequence);
  for (const auto& s : list) node.push_back(datasets::yaml_string_node(s));
  return node;
}

// calibrated.urdf: the input URDF with the offsets (and, --model full, the
// origin errors) folded in; a DH/MDH robot's full model as the generated URDF
// of its calibrated chain.
std::string calibrated_urdf_of(const kinematics::RobotModel& robot, const solver::CalibrationResult& r) {
  if (robot.urdf) return datasets::calibrated_urdf_of(robot, r.offsets_rad, r.origin_corrections, std::nullopt);
  return datasets::chain_urdf(solver::calibrated_model(robot, r), r.offsets_rad);
}

datasets::ResultFile result_file_of(const solver::CalibrationResult& r, const solver::Verdict& verdict,
                                    const std::optional<VisionSummary>& vision, const std::filesystem::path& dataset_dir,
                                    const std::filesystem::path& out_dir) {
  datasets::ResultFile f;
  f.extra["dataset"] = datasets::yaml_string_node(dataset_path_from(out_dir, dataset_dir));
  f.joint_offsets_rad = r.offsets_rad;
  f.joint_offsets_sigma_rad = r.offsets_sigma_rad;
  f.identifiable = r.identifiable;
  f.T_base_fixture = r.T_base_fixture;
  f.residual_rms_mm = r.residual_rms_mm;
  f.records_used = r.records_used;
  f.method = r.method;
  if (!r.link_parameters.empty()) {
    f.extra["model"] = "full";
    f.extra["link_parameters"] = link_parameters_node(r.link_parameters);
  }
  f.status = verdict.accepted ? "accepted" : "rejected";
  if (!verdict.accepted) f.rejection = verdict.rejection;
  for (const solver::SetAside& o : verdict.outliers) f.outliers.push_back({o.record_id, o.reason});
  f.extra["diagnosis"] = yaml_of(verdict.diagnosis);
  f.extra["fit_p_value"] = datasets::yaml_double_node(verdict.p_value);
  if (verdict.held_out_p_value) f.extra["held_out_p_value"] = datasets::yaml_double_node(*verdict.held_out_p_value);
  // Optional keys beyond the contract's, for people and tools that want more.
  f.extra["identifiability"] = yaml_of(r.identifiability);
  f.extra["gauges"] = yaml_of(r.gauges);
  f.extra["warnings"] = yaml_of(r.warnings);
  if (std::isfinite(r.reduced_chi2)) f.extra["reduced_chi2"] = datasets::yaml_double_node(r.reduced_chi2);
  if (std::isfinite(r.condition_number)) f.extra["condition_number"] = datasets::yaml_double_node(r.condition_number);
  f.extra["iterations"] = r.iterations;
  YAML::Node correlations(YAML::NodeType::Sequence);
  for (const auto& c : r.strong_correlations) {
    YAML::Node entry;
    entry["first"] = datasets::yaml_string_node(c.first);
    entry["second"] = datasets::yaml_string_node(c.second);
    entry["rho"] = datasets::yaml_double_node(c.rho);
    correlations.push_back(entry);
  }
  f.extra["strong_correlations"] = correlations;
  YAML::Node down(YAML::NodeType::Sequence);
  for (int id : r.downweighted_records) down.push_back(id);
  f.extra["downweighted_records"] = down;
  if (vision) {
    f.extra["vision_frames_used"] = static_cast<int>(vision->used.size());
    f.extra["vision_frames_rejected"] = yaml_of(vision->rejected);
  }
  return f;
}

// result.yaml's content, with (--model full) the held-out comparison of the two models.
datasets::ResultFile result_file_with_comparison(const CalibrationJob& job, const std::filesystem::path& dataset_dir,
                                                 const std::filesystem::path& out_dir) {
  datasets::ResultFile f = result_file_of(job.result, job.verdict, job.vision, dataset_dir, out_dir);
  if (job.offsets_held_out_rms_mm && job.validation && job.validation->held_out_rms_mm) {
    YAML::Node comparison;
    comparison["scheme"] = "records";
    comparison["folds"] = job.validation->folds;
    comparison["full_mm"] = datasets::yaml_double_node(*job.validation->held_out_rms_mm);
    comparison["offsets_mm"] = datasets::yaml_double_node(*job.offsets_held_out_rms_mm);
    f.extra["held_out_comparison"] = comparison;
  }
  return f;
}

// Frame i's image, decoded and of the camera's size; anything else is an
// error naming the dataset file and the frame (CONTRACT.md §7).
cv::Mat read_frame_image(const datasets::Dataset& dataset, const std::filesystem::path& dataset_dir, std::size_t i) {
  const records::CameraFrame& frame = dataset.frames[i];
  const std::string file = (dataset_dir / "dataset.yaml").string();
  const std::string where = "frames[" + std::to_string(i) + "].image";
  vision::ImageFile read = vision::read_image_file(dataset_dir / frame.image);
  if (!read.problem.empty()) throw datasets::FileError(file, where, "'" + frame.image + "': " + read.problem);
  const vision::CameraModel& camera = *dataset.camera;
  if (read.image.cols != camera.width_px || read.image.rows != camera.height_px) {
    throw datasets::FileError(file, where,
                              "'" + frame.image + "' is " + std::to_string(read.image.cols) + " x " +
                                  std::to_string(read.image.rows) + " px but the dataset's camera is " +
                                  std::to_string(camera.width_px) + " x " + std::to_string(camera.height_px) + " px");
  }
  return read.image;
}

// The solve and its verdict. The paper baseline has no noise model of its
// own: its result stands or falls with the full model's verdict on the same
// records (a dataset the full model rejects is no better for the baseline).
void solve_and_judge(CalibrationJob& job, const CalibrationJobOptions& options) {
  solver::CheckedCalibration checked = solver::calibrate_with_verdict(job.problem, options.solver, options.verdict);
  job.verdict = std::move(checked.verdict);
  if (options.method == "paper") {
    job.result = solver::calibrate_paper(job.problem, options.paper);
    job.verdict.notes.push_back("the paper method has no noise model: the verdict is the full model's on the same records");
  } else {
    job.result = std::move(checked.result);
  }
}

}  // namespace

std::string dataset_path_from(const std::filesystem::path& out_dir, const std::filesystem::path& dataset_dir) {
  std::error_code error;
  const std::filesystem::path from = std::filesystem::weakly_canonical(std::filesystem::absolute(out_dir), error);
  const std::filesystem::path to = std::filesystem::weakly_canonical(std::filesystem::absolute(dataset_dir), error);
  if (error) return std::filesystem::absolute(dataset_dir).lexically_normal().string();
  // Relative while the two stay together (the same directory, one inside
  // the other, or siblings), so that moving both keeps the link; else absolute.
  const std::filesystem::path relative = to.lexically_relative(from);
  int up = 0;
  for (const auto& part : relative) up += part == "..";
  return relative.empty() || up > 1 ? to.generic_string() : relative.generic_string();
}

solver::SolverOptions default_job_solver_options() {
  solver::SolverOptions options;
  options.free_psd_geometry = true;
  options.free_laser_mount = true;
  return options;
}

solver::CalibrationProblem problem_from_dataset(const datasets::Dataset& dataset, const CalibrationJobOptions& options) {
  solver::CalibrationProblem p;
  p.robot = dataset.robot;
  p.laser = dataset.laser;
  p.fixture = dataset.fixture;
  p.records = dataset.records;
  p.noise = dataset.noise.value_or(records::HardwareNoise{});
  if (options.joint_noise_rad) p.noise.joint_rad = *options.joint_noise_rad;
  if (options.psd_noise_mm) p.noise.psd_mm = *options.psd_noise_mm;
  if (options.solver.full_model) {
    p.link_tolerance_mm = options.link_tolerance_mm;
    p.link_tolerance_rad = options.link_tolerance_rad;
  }
  if (!(p.noise.joint_rad >= 0.0) || !std::isfinite(p.noise.joint_rad))
    throw std::invalid_argument("joint noise must be a finite number >= 0 rad");
  if (!(p.noise.psd_mm > 0.0) || !std::isfinite(p.noise.psd_mm))
    throw std::invalid_argument("PSD noise must be a finite number > 0 mm");
  return p;
}

VisionSummary fixture_from_frames(const datasets::Dataset& dataset, const std::filesystem::path& dataset_dir,
                                  const std::optional<Eigen::Isometry3d>& T_flange_camera) {
  VisionSummary summary;
  if (!dataset.camera || dataset.frames.empty()) return summary;
  const vision::CameraModel& camera = *dataset.camera;
  const Eigen::Isometry3d hand_eye = T_flange_camera.value_or(camera.T_flange_camera);
  vision::TagDetector detector(dataset.fixture);
  std::vector<Eigen::Isometry3d> poses;
  for (std::size_t i = 0; i < dataset.frames.size(); ++i) {
    const records::CameraFrame& frame = dataset.frames[i];
    if (frame.laser_on) continue;  // laser-on frames carry the spot; the pose comes from the dark ones
    const cv::Mat image = read_frame_image(dataset, dataset_dir, i);
    const auto detections = detector.detect(image);
    const vision::FixturePose pose = vision::estimate_fixture_pose(camera, dataset.fixture, detections);
    if (pose.status != vision::PoseStatus::ok) {
      summary.rejected.push_back(frame.image + ": " + vision::to_string(pose.status) +
                                 (pose.messages.empty() ? "" : " (" + pose.messages.front() + ")"));
      continue;
    }
    poses.push_back(kinematics::flange_pose(dataset.robot, frame.joints) * hand_eye * pose.T_camera_fixture);
    summary.used.push_back(frame.image);
  }
  if (!poses.empty()) summary.T_base_fixture = mean_pose(poses);
  return summary;
}

namespace {

// The dataset read and checked, and the solver's problem built from it.
CalibrationJob read_job(const std::filesystem::path& dataset_dir, const CalibrationJobOptions& options) {
  CalibrationJob job;
  job.dataset = datasets::read_dataset(dataset_dir);
  const std::string dataset_file = (dataset_dir / "dataset.yaml").string();
  if (job.dataset.records.empty())
    throw datasets::FileError(dataset_file, "records", "no records: nothing to calibrate from (no aligned pose recorded)");
  // A zero PSD noise cannot weight the readings; in the file, that is the file's fault.
  if (job.dataset.noise && !options.psd_noise_mm && !(job.dataset.noise->psd_mm > 0.0)) {
    throw datasets::FileError(dataset_file, "noise.psd_mm",
                              "expected a PSD noise > 0 mm to weight the readings (or give --psd-noise)");
  }
  job.problem = problem_from_dataset(job.dataset, options);
  // Where to start: the caller's estimate, else the session's recorded one;
  // a fixture pose from the frames (vision_step) replaces both.
  job.problem.T_base_fixture_guess = options.T_base_fixture_guess ? options.T_base_fixture_guess
                                                                  : job.dataset.T_base_fixture_estimate;
  return job;
}

// --hand-eye: T_flange_camera from the dataset's laser-off frames.
Eigen::Isometry3d hand_eye_from_frames(const datasets::Dataset& dataset, const std::filesystem::path& dataset_dir) {
  std::vector<vision::HandEyeView> views;
  vision::TagDetector detector(dataset.fixture);
  for (std::size_t i = 0; i < dataset.frames.size(); ++i) {
    const records::CameraFrame& frame = dataset.frames[i];
    if (frame.laser_on) continue;
    const cv::Mat image = read_frame_image(dataset, dataset_dir, i);
    views.push_back({kinematics::flange_pose(dataset.robot, frame.joints), detector.detect(image)});
  }
  const auto he = vision::calibrate_hand_eye(*dataset.camera, dataset.fixture, views);
  if (!he.converged) {
    throw std::runtime_error("--hand-eye: the hand-eye estimate from " + std::to_string(views.size()) +
                             " frames did not converge" + (he.messages.empty() ? "" : ": " + he.messages.front()));
  }
  return he.T_flange_camera;
}

// Offline vision on the dataset's frames: the fixture pose to start from.
void vision_step(CalibrationJob& job, const std::filesystem::path& dataset_dir, const CalibrationJobOptions& options) {
  if (!options.vision || !job.dataset.camera || job.dataset.frames.empty()) return;
  std::optional<Eigen::Isometry3d> hand_eye;
  if (options.hand_eye) {
    hand_eye = hand_eye_from_frames(job.dataset, dataset_dir);
    job.T_flange_camera_estimate = hand_eye;
  }
  job.vision = fixture_from_frames(job.dataset, dataset_dir, hand_eye);
  if (job.vision->T_base_fixture) job.problem.T_base_fixture_guess = job.vision->T_base_fixture;
}

// A solve that did not converge, or determines no offset at all, is an error.
void check_solved(const CalibrationJob& job, const std::filesystem::path& dataset_dir, const std::string& method) {
  if (!job.result.converged) {
    throw std::runtime_error(dataset_dir.string() + ": the " + method + " calibration did not converge: " +
                             job.result.status);
  }
  // docs/ARCHITECTURE.md §1: never report a number the data cannot determine; a
  // result that determines no offset at all is a dataset too small to use.
  if (std::none_of(job.result.identifiable.begin(), job.result.identifiable.end(), [](bool b) { return b; })) {
    throw datasets::FileError((dataset_dir / "dataset.yaml").string(), "records",
                              std::to_string(job.dataset.records.size()) + " records identify none of the " +
                                  std::to_string(job.dataset.robot.joint_count()) +
                                  " joint offsets (too few poses, or poses that do not excite them)");
  }
}

// `--model full`: the same folds fitted with the offsets model; a full model
// that predicts the held-out records worse follows the noise, not the arm,
// and is rejected (issue 19: never worse held out than --model offsets).
void judge_full_against_offsets(CalibrationJob& job, const solver::CalibrationProblem& used,
                                solver::SolverOptions fold_options, int folds) {
  fold_options.full_model = false;
  const solver::CrossValidation offsets = solver::cross_validate(used, fold_options, folds, 0.0);
  if (!offsets.held_out_rms_mm || !job.validation->held_out_rms_mm) {
    job.verdict.notes.push_back("the full and the offsets models could not be compared on held-out records");
    return;
  }
  job.offsets_held_out_rms_mm = offsets.held_out_rms_mm;
  if (!job.verdict.accepted || !(*job.validation->held_out_rms_mm > *offsets.held_out_rms_mm)) return;
  char text[400];
  std::snprintf(text, sizeof text,
                "the full model predicts the records it was not fitted on worse than the joint offsets alone (%d-fold "
                "held-out RMS: full %.4f mm, offsets %.4f mm): its origin errors follow the noise of these records, not "
                "the arm; use --model offsets, or record poses spread wider over the workspace",
                folds, *job.validation->held_out_rms_mm, *offsets.held_out_rms_mm);
  job.verdict.accepted = false;
  job.verdict.rejection = text;
}

// The report's accuracy section and the k-fold validation on the records used.
void validation_step(CalibrationJob& job, const CalibrationJobOptions& options) {
  if (options.method != "full") return;
  std::optional<Eigen::VectorXd> truth;
  if (job.dataset.ground_truth) truth = job.dataset.ground_truth->joint_offsets_rad;
  // The workspace accuracy section compares offsets with a truth of offsets;
  // a full model's origin errors are not in it (calibrated.urdf carries them).
  if (options.tool_accuracy && options.solver.full_model)
    job.verdict.notes.push_back("no workspace accuracy section for --model full: it compares offsets with a truth of "
                                "offsets; the held-out records judge the full model");
  if (options.tool_accuracy && !options.solver.full_model) job.accuracy = solver::tool_accuracy(job.dataset.robot, job.result, truth);
  const solver::CalibrationProblem used = solver::without_records(job.problem, job.verdict.outliers);
  const int count = static_cast<int>(used.records.size());
  int folds = options.folds >= 2 && count >= 4 * options.folds ? options.folds : 0;
  // The full model is never accepted unchecked: too few records for k folds, leave one out.
  if (folds == 0 && options.folds >= 2 && options.solver.full_model && count >= 3) folds = count;
  if (folds == 0) {
    if (options.solver.full_model)
      job.verdict.notes.push_back("--model full without held-out records (--folds 0, or fewer than 3 records): whether its "
                                  "origin errors generalise was not checked");
    return;
  }
  solver::SolverOptions fold_options = options.solver;
  fold_options.analyse = true;  // gauges (and the sigmas the held-out test needs) in every fold as in the full solve
  job.validation = solver::cross_validate(used, fold_options, folds, job.result.residual_rms_mm);
  // "Never worse than before": records the fit never saw must fit the noise
  // model too, or the result is rejected (docs/VERDICT.md).
  solver::judge_held_out(*job.validation, options.verdict, job.verdict);
  if (options.solver.full_model) judge_full_against_offsets(job, used, fold_options, folds);
}

// result.yaml, the reports and (URDF robot, accepted) calibrated.urdf.
// Everything is composed before anything is written; then each file is
// written atomically, result.yaml last, and a failure part way removes
// what this run wrote, so a failed run leaves no partial set behind.
void write_outputs(CalibrationJob& job, const std::filesystem::path& dataset_dir, const std::filesystem::path& out_dir) {
  ReportInputs inputs;
  inputs.dataset_dir = dataset_dir;
  inputs.dataset = &job.dataset;
  inputs.result = &job.result;
  inputs.verdict = &job.verdict;
  inputs.accuracy = job.accuracy;
  inputs.validation = job.validation;
  inputs.vision = job.vision;
  inputs.generated_at = utc_now();
  inputs.out_dir = out_dir;

  job.result_path = out_dir / "result.yaml";
  job.report_html_path = out_dir / "report.html";
  job.report_markdown_path = out_dir / "report.md";
  RenderedReport report = render_report(inputs);
  std::vector<std::pair<std::filesystem::path, std::string>> outputs = {
      {job.report_html_path, std::move(report.html)},
      {job.report_markdown_path, std::move(report.markdown)},
      {job.result_path, datasets::result_to_yaml(result_file_with_comparison(job, dataset_dir, out_dir))}};
  // CONTRACT.md §6 (1.1): the offsets folded into the input URDF; never for a
  // rejected result, which nothing may apply.
  // For --model full the origin errors too, and for a DH/MDH robot the
  // generated URDF of the calibrated chain (there is no input URDF to edit).
  const bool full = !job.result.link_parameters.empty();
  if (job.accepted() && (job.dataset.robot.urdf || full))
    outputs.insert(outputs.begin(), {out_dir / "calibrated.urdf", calibrated_urdf_of(job.dataset.robot, job.result)});
  job.summary = std::move(report.terminal);
  // A rejected result must not sit beside an earlier run's calibrated.urdf.
  std::vector<std::filesystem::path> stale;
  if (!(job.accepted() && (job.dataset.robot.urdf || full))) stale.push_back(out_dir / "calibrated.urdf");
  datasets::write_output_set(out_dir, outputs, stale);
}

}  // namespace

CalibrationJob run_calibration_job(const std::filesystem::path& dataset_dir, const std::filesystem::path& out_dir,
                                   const CalibrationJobOptions& options) {
  if (options.method != "full" && options.method != "paper")
    throw std::invalid_argument("--method: expected full or paper, got '" + options.method + "'");
  // Refuse an unusable --out now, not after the solve.
  datasets::check_output_directory(out_dir);
  CalibrationJob job = read_job(dataset_dir, options);
  vision_step(job, dataset_dir, options);
  solve_and_judge(job, options);
  check_solved(job, dataset_dir, options.method);
  validation_step(job, options);
  write_outputs(job, dataset_dir, out_dir);
  return job;
}

}  // namespace pointcal::app
