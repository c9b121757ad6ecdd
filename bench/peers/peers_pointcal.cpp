// pointcal's side of the peer comparison (bench/peers/README.md).
//
//   peers_pointcal solve DATASET_DIR --problem FILE --result FILE [--repeat N]
//     reads the dataset as `pointcal calibrate --no-vision` does, writes the
//     problem for the peers (JSON) and pointcal's solutions and solve times:
//     the full model as calibrate runs it (SVD, gauges, covariance), the same
//     estimate alone with the gauges held fixed (what the peers compute), and
//     the paper baseline. Times exclude process start-up and file parsing
//     (parsing is timed separately); CPU time, the median of N solves.
//   peers_pointcal subset DATASET_DIR OUT_DIR N
//     writes N of the dataset's records, evenly spaced (frames dropped), as a new dataset.
//   peers_pointcal with-reads DATASET_DIR OUT_DIR
//     the same dataset with `psd.<id>.reads` set on every reading (1, 2, 4,
//     8 or 16 by record and PSD, as the session's 4-16 reads vary): the
//     sigma/sqrt(reads) weighting then differs between readings, so a peer
//     that ignores reads disagrees (the ctest peers.sample_agreement).
#include <algorithm>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "peer_problem.hpp"
#include "pointcal/app/calibration_job.hpp"
#include "pointcal/datasets/dataset.hpp"

using namespace pointcal;

namespace {

// CPU time of the process (as the peers measure theirs): robust to other
// jobs on a shared machine, and pointcal solves on one thread.
double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string times_json(const std::vector<double>& times) {
  return "\"time_s\": " + peers::json::number(median(times)) + ", \"times_s\": " + peers::json::vector(times);
}

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
}

template <typename Solve> std::vector<double> timed(int repeat, Solve solve) {
  std::vector<double> times;
  for (int k = 0; k < repeat; ++k) {
    const double start = cpu_seconds();
    solve();
    times.push_back(cpu_seconds() - start);
  }
  return times;
}

int solve(const std::filesystem::path& dir, const std::filesystem::path& problem_path,
          const std::filesystem::path& result_path, int repeat) {
  const double parse_start = cpu_seconds();
  const datasets::Dataset dataset = datasets::read_dataset(dir);
  solver::CalibrationProblem problem = app::problem_from_dataset(dataset, app::CalibrationJobOptions{});
  problem.T_base_fixture_guess = dataset.T_base_fixture_estimate;
  const double parse_s = cpu_seconds() - parse_start;

  // The full model exactly as `pointcal calibrate --no-vision` runs it.
  const solver::SolverOptions options = app::default_job_solver_options();
  solver::CalibrationResult full;
  const std::vector<double> full_times = timed(repeat, [&] { full = solver::calibrate(problem, options); });
  if (!full.converged) throw std::runtime_error(dir.string() + ": the full model did not converge: " + full.status);

  // The estimate alone with pointcal's gauges held fixed: the peers' job.
  peers::PeerSettings settings;
  settings.free_psd_geometry = options.free_psd_geometry;
  settings.free_laser_mount = options.free_laser_mount;
  settings.weight_updates = options.weight_updates;
  // The offsets the full solve held (its gauges): those without a column.
  for (int i = 0; i < static_cast<int>(full.offsets_rad.size()); ++i) {
    const solver::ParameterId offset{solver::ParameterKind::joint_offset, i, 0};
    if (std::none_of(full.parameters.begin(), full.parameters.end(),
                     [&](const solver::NamedParameter& q) { return q.id == offset; }))
      settings.fixed_joints.push_back(i);
  }
  solver::SolverOptions estimate_options = options;
  estimate_options.analyse = false;
  estimate_options.fixed_joints = settings.fixed_joints;
  solver::CalibrationResult estimate;
  const std::vector<double> estimate_times =
      timed(repeat, [&] { estimate = solver::calibrate(problem, estimate_options); });

  const solver::PaperOptions paper_options;
  settings.paper_bound_rad = paper_options.bound_rad;
  settings.paper_parallel_tolerance_rad = paper_options.parallel_tolerance_rad;
  settings.paper_max_pairs = paper_options.max_pairs;
  solver::CalibrationResult paper;
  const std::vector<double> paper_times = timed(repeat, [&] { paper = solver::calibrate_paper(problem, paper_options); });

  // One start: the fixture pose of pointcal's answer. pointcal solves the
  // cheapest few distinct fixture minima of its first stage to the end and
  // keeps the best (SolverOptions::max_starts); the peers keep one first-stage
  // minimum. Started in the basin pointcal chose, they test the model and the
  // minimum (to 1e-8 rad), not the start search.
  const std::vector<Eigen::Isometry3d> starts{full.T_base_fixture};
  write_text(problem_path, peers::problem_json(problem, starts, settings));

  std::ostringstream o;
  o << "{\"tool\": \"pointcal\", \"records\": " << full.records_used << ", \"parse_s\": " << peers::json::number(parse_s)
    << ",\n \"full_analysed\": {\"solution\": " << peers::solution_json(full, problem) << ", " << times_json(full_times)
    << "},\n \"full\": {\"solution\": " << peers::solution_json(estimate, problem) << ", " << times_json(estimate_times)
    << "},\n \"paper\": {\"solution\": " << peers::solution_json(paper, problem) << ", " << times_json(paper_times)
    << ", \"bound_rad\": " << peers::json::number(paper_options.bound_rad)
    << "}}\n";
  write_text(result_path, o.str());
  std::cout << dir.string() << ": " << full.records_used << " records, gauges " << peers::json::ints(settings.fixed_joints)
            << ", full " << median(full_times) * 1e3 << " ms (estimate alone " << median(estimate_times) * 1e3
            << " ms), paper " << median(paper_times) * 1e3 << " ms\n";
  return 0;
}

int subset(const std::filesystem::path& in, const std::filesystem::path& out, int count) {
  datasets::Dataset dataset = datasets::read_dataset(in);
  if (count < 1 || count > static_cast<int>(dataset.records.size()))
    throw std::invalid_argument(in.string() + ": asked for " + std::to_string(count) + " records, it has " +
                                std::to_string(dataset.records.size()));
  // Evenly spaced, so every target of the plan keeps its share.
  std::vector<records::Record> kept;
  const std::size_t total = dataset.records.size();
  for (int k = 0; k < count; ++k) kept.push_back(dataset.records[static_cast<std::size_t>(k) * total / count]);
  for (auto& r : kept) r.images.clear();
  dataset.records = std::move(kept);
  dataset.frames.clear();
  datasets::write_dataset(out, dataset);
  return 0;
}

int with_reads(const std::filesystem::path& in, const std::filesystem::path& out) {
  datasets::Dataset dataset = datasets::read_dataset(in);
  static const int counts[5] = {1, 2, 4, 8, 16};
  for (std::size_t r = 0; r < dataset.records.size(); ++r) {
    std::size_t k = 0;
    for (auto& [id, reading] : dataset.records[r].psd) reading.reads = counts[(r * 3 + k++) % 5];
    dataset.records[r].images.clear();
  }
  dataset.frames.clear();
  datasets::write_dataset(out, dataset);
  return 0;
}

int usage() {
  std::cerr << "usage: peers_pointcal solve DATASET_DIR --problem FILE --result FILE [--repeat N]\n"
               "       peers_pointcal subset DATASET_DIR OUT_DIR N\n"
               "       peers_pointcal with-reads DATASET_DIR OUT_DIR\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::vector<std::string> args(argv + 1, argv + argc);
    if (args.size() == 4 && args[0] == "subset") return subset(args[1], args[2], std::stoi(args[3]));
    if (args.size() == 3 && args[0] == "with-reads") return with_reads(args[1], args[2]);
    if (args.size() < 2 || args[0] != "solve") return usage();
    std::filesystem::path problem, result;
    int repeat = 5;
    for (std::size_t k = 2; k + 1 < args.size(); k += 2) {
      if (args[k] == "--problem") problem = args[k + 1];
      else if (args[k] == "--result") result = args[k + 1];
      else if (args[k] == "--repeat") repeat = std::stoi(args[k + 1]);
      else return usage();
    }
    if (problem.empty() || result.empty() || repeat < 1 || args.size() % 2) return usage();
    return solve(args[1], problem, result, repeat);
  } catch (const std::exception& e) {
    std::cerr << "peers_pointcal: " << e.what() << "\n";
    return 1;
  }
}
