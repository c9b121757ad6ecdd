#include "pointcal/app/contact_job.hpp"

#include <algorithm>
#include <cstdio>

#include "pointcal/datasets/yaml_scalars.hpp"
#include "pointcal/solver/chi_square.hpp"
#include "pointcal/solver/contact_verdict.hpp"
#include "pointcal/solver/verdict.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/app/contact_report.hpp"
#include "pointcal/datasets/atomic_file.hpp"
#include "pointcal/datasets/calibrated_urdf.hpp"
#include "pointcal/datasets/export_formats.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "link_parameters_node.hpp"

namespace pointcal::app {
namespace {

YAML::Node number(double value) { return datasets::yaml_double_node(value); }

YAML::Node vector_node(const Eigen::Vector3d& v) {
  YAML::Node node(YAML::NodeType::Sequence);
  for (int c = 0; c < 3; ++c) node.push_back(number(v[c]));
  node.SetStyle(YAML::EmitterStyle::Flow);
  return node;
}

YAML::Node strings(const std::vector<std::string>& list) {
  YAML::Node node(YAML::NodeType::Sequence);
  for (const auto& s : list) node.push_back(datasets::yaml_string_node(s));
  return node;
}

datasets::ResultFile result_file_of(const solver::ContactResult& r, int records, const std::string& rejection) {
  datasets::ResultFile f;
  f.joint_offsets_rad = r.offsets_rad;
  f.joint_offsets_sigma_rad = r.offsets_sigma_rad;
  f.identifiable = r.identifiable;
  f.residual_rms_mm = r.residual_rms_mm;  // at the sockets: RMS of |ball - socket|
  f.records_used = records;
  f.method = r.link_parameters.empty() ? "offsets" : "full";
  f.extra["constraint"] = "contact";
  f.status = rejection.empty() ? "accepted" : "rejected";
  if (!rejection.empty()) f.rejection = rejection;
  f.extra["identifiability"] = strings(r.identifiability);
  f.extra["gauges"] = strings(r.gauges);
  f.extra["warnings"] = strings(r.warnings);
  f.extra["reduced_chi2"] = number(r.reduced_chi2);
  f.extra["iterations"] = r.iterations;
  f.extra["tool_point"] = vector_node(r.tool_point_tip_mm);
  f.extra["tool_point_sigma"] = r.tool_point_sigma_mm ? vector_node(*r.tool_point_sigma_mm) : YAML::Node(YAML::NodeType::Null);
  YAML::Node sockets(YAML::NodeType::Sequence);
  for (const solver::SocketScatter& s : r.sockets) {
    YAML::Node entry;
    entry["id"] = s.socket;
    entry["position"] = vector_node(s.position_base_mm);
    entry["position_sigma"] = s.position_sigma_mm ? vector_node(*s.position_sigma_mm) : YAML::Node(YAML::NodeType::Null);
    entry["records"] = s.records;
    entry["scatter_mm"] = number(s.mean_distance_mm);
    entry["rms_residual_mm"] = number(s.rms_residual_mm);
    sockets.push_back(entry);
  }
  f.extra["sockets"] = sockets;
  YAML::Node distances(YAML::NodeType::Sequence);
  for (const solver::DistanceError& d : r.distances) {
    YAML::Node entry;
    entry["between"] = strings({d.socket_a, d.socket_b});
    entry["between"].SetStyle(YAML::EmitterStyle::Flow);
    entry["nominal_mm"] = number(d.nominal_mm);
    entry["estimated_mm"] = number(d.estimated_mm);
    distances.push_back(entry);
  }
  f.extra["distance_errors"] = distances;
  if (!r.link_parameters.empty()) f.extra["link_parameters"] = link_parameters_node(r.link_parameters);
  return f;
}

// `--model full` must not predict what it did not see worse than the
// offsets alone (an arm too noisy for its many parameters): compared on
// held-out placements or postures; worse rejects, in words.
void judge_full_against_offsets(const solver::ContactProblem& problem, const solver::ContactOptions& options,
                                ContactJob& job) {
  job.held_out = solver::compare_held_out(problem, options);
  if (job.held_out->held_out == 0) {
    job.result.warnings.push_back("no held-out comparison of the full model with the offsets was possible (no "
                                  "socket has two postures to leave one out): nothing shows it generalises");
    job.held_out.reset();
    return;
  }
  if (!job.held_out->full_is_worse()) return;
  char text[480];
  std::snprintf(text, sizeof text,
                "the full model predicts what it was not fitted on worse than the joint offsets alone (held out, %d "
                "%s folds: full %.3f mm, offsets %.3f mm): its link errors follow the noise of these data, not the "
                "arm; use --model offsets, or record postures at more placements",
                job.held_out->folds, job.held_out->scheme.c_str(), job.held_out->full_mm, job.held_out->offsets_mm);
  job.rejection = text;
}

// The link of the written calibrated.urdf `text` at the ball centre: the
// tip link when a fixed joint carries it (or a generated URDF's flange),
// else the added <tip>_ball.
std::string ball_link_of(const kinematics::RobotModel& robot, const std::string& text) {
  if (!robot.urdf) return "flange";
  return text.find("<link name=\"" + datasets::ball_link_name(robot) + "\"") != std::string::npos
             ? datasets::ball_link_name(robot) : robot.urdf->tip_link;
}

// calibrated.urdf of an accepted contact fit: the input URDF with every
// estimate folded in, or (DH/MDH robot) the generated URDF of the calibrated
// chain with the flange moved to the ball centre. Its tip link is the ball.
std::string calibrated_urdf_of(const kinematics::RobotModel& robot, const solver::ContactResult& r) {
  if (robot.urdf) return datasets::calibrated_urdf_of(robot, r.offsets_rad, r.origin_corrections, r.tool_point_tip_mm);
  kinematics::RobotModel model = solver::calibrated_model(robot, r);
  model.T_linkN_flange.translate(r.tool_point_tip_mm);
  return datasets::chain_urdf(model, r.offsets_rad);
}

}  // namespace

bool is_contact_dataset(const std::filesystem::path& dataset_dir) {
  try {
    const YAML::Node root = YAML::LoadFile((dataset_dir / "dataset.yaml").string());
    return root.IsMap() && root["contact"];
  } catch (const std::exception&) {
    return false;
  }
}

solver::ContactProblem contact_problem_from_dataset(const datasets::Dataset& dataset, const ContactJobOptions& options) {
  if (!dataset.contact) throw std::invalid_argument("not a contact dataset (no contact: section)");
  const datasets::ContactSetup& contact = *dataset.contact;
  solver::ContactProblem problem;
  problem.robot = dataset.robot;
  problem.tool_point_tip_mm = contact.tool_point_tip_mm;
  problem.tool_tolerance_mm = contact.tool_tolerance_mm;
  for (const auto& socket : contact.sockets) {
    problem.socket_names.push_back(socket.id);
    problem.socket_groups.push_back(socket.group);
  }
  for (const auto& record : dataset.records)
    problem.records.push_back({record.id, contact.socket_index(record.target), record.joints});
  for (const auto& d : contact.distances)
    problem.distances.push_back({contact.socket_index(d.socket_a), contact.socket_index(d.socket_b), d.distance_mm});
  problem.joint_noise_rad = dataset.noise ? dataset.noise->joint_rad : kDefaultContactJointNoiseRad;
  problem.contact_noise_mm = contact.contact_noise_mm.value_or(kDefaultContactNoiseMm);
  if (options.joint_noise_rad) problem.joint_noise_rad = *options.joint_noise_rad;
  if (options.contact_noise_mm) problem.contact_noise_mm = *options.contact_noise_mm;
  problem.distance_sigma_mm = options.distance_sigma_mm;
  return problem;
}


ContactJob run_contact_job(const std::filesystem::path& dataset_dir, const std::filesystem::path& out_dir,
                           const ContactJobOptions& options) {
  if (options.model != "offsets" && options.model != "full")
    throw std::invalid_argument("--model: expected offsets or full, got '" + options.model + "'");
  if (!(options.link_tolerance_mm >= 0.0 && std::isfinite(options.link_tolerance_mm)) ||
      !(options.link_tolerance_rad >= 0.0 && std::isfinite(options.link_tolerance_rad)))
    throw std::invalid_argument("--link-tolerance-mm / --link-tolerance-rad: expected finite numbers >= 0");
  datasets::check_output_directory(out_dir);
  ContactJob job;
  job.dataset = datasets::read_dataset(dataset_dir);
  const std::string file = (dataset_dir / "dataset.yaml").string();
  if (job.dataset.records.empty()) throw datasets::FileError(file, "records", "no records: nothing to calibrate from");
  if (job.dataset.contact && job.dataset.contact->contact_noise_mm && !(*job.dataset.contact->contact_noise_mm > 0.0) &&
      !options.contact_noise_mm)
    throw datasets::FileError(file, "noise.contact_mm", "expected a ball play > 0 mm to weight the records");
  job.problem = contact_problem_from_dataset(job.dataset, options);
  solver::ContactOptions solver_options = options.solver;
  if (options.model == "full") {
    solver_options.full_model = true;
    if (options.link_tolerance_mm > 0) job.problem.link_tolerance_mm = options.link_tolerance_mm;
    if (options.link_tolerance_rad > 0) job.problem.link_tolerance_rad = options.link_tolerance_rad;
  }
  const solver::CheckedContacts checked = solver::calibrate_contacts_with_verdict(job.problem, solver_options);
  job.result = checked.result;
  job.rejection = checked.rejection;
  job.outliers = checked.outliers;
  if (options.model == "full" && job.accepted()) judge_full_against_offsets(checked.problem, solver_options, job);
  job.result_path = out_dir / "result.yaml";
  datasets::ResultFile result_file = result_file_of(job.result, static_cast<int>(checked.problem.records.size()), job.rejection);
  for (const solver::SetAside& o : checked.outliers) result_file.outliers.push_back({o.record_id, o.reason});
  if (job.held_out) {
    YAML::Node held;
    held["scheme"] = job.held_out->scheme;
    held["folds"] = job.held_out->folds;
    held["full_mm"] = number(job.held_out->full_mm);
    held["offsets_mm"] = number(job.held_out->offsets_mm);
    result_file.extra["held_out_comparison"] = held;
  }
  result_file.extra["dataset"] = datasets::yaml_string_node(dataset_path_from(out_dir, dataset_dir));
  std::vector<std::pair<std::filesystem::path, std::string>> outputs;
  std::string ball_link;  // the calibrated.urdf link at the ball centre, when written
  if (job.accepted()) {  // never for a rejected result, which nothing may apply
    job.calibrated_urdf_path = out_dir / "calibrated.urdf";
    outputs.push_back({job.calibrated_urdf_path, calibrated_urdf_of(job.dataset.robot, job.result)});
    ball_link = ball_link_of(job.dataset.robot, outputs.back().second);
  }
  const std::vector<ReportSection> sections = contact_report_sections(job, dataset_dir);
  const std::string title = "Contact calibration: " + job.dataset.robot.name;
  outputs.push_back({out_dir / "report.md", sections_markdown(title, sections)});
  outputs.push_back({out_dir / "report.html", sections_html(title, sections)});
  outputs.push_back({job.result_path, datasets::result_to_yaml(result_file)});
  // A rejected result must not sit beside an earlier run's calibrated.urdf.
  std::vector<std::filesystem::path> stale;
  if (!job.accepted()) stale.push_back(out_dir / "calibrated.urdf");
  datasets::write_output_set(out_dir, outputs, stale);
  job.summary = sections_terminal(sections);
  if (job.accepted())
    job.summary += "wrote " + job.calibrated_urdf_path.string() + " (the ball centre is link '" + ball_link + "')\n";
  return job;
}

}  // namespace pointcal::app
