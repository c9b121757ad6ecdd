// Soak: hundreds of short simulated sessions under injected faults, some
// interrupted after a record and resumed. Counts sessions completed, records
// acknowledged and found on disk, records lost (acknowledged by the sink but
// not in dataset.yaml, or changed: must be 0), planned poses recorded twice
// (must be 0), unsafe commands (an independent sim::SafetyMonitorArm around
// the simulated arm: joint limits and servo step from the arm's own
// readings; must be 0), faults injected by the world and faults the session
// reported. Exit status 1 when a must-be-0 count is not 0.
//
//   soak_faults [--sessions N] [--seed S] [--poses-per-target K] [--interrupt-every M] [--dir DIR]
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include <yaml-cpp/yaml.h>

#include "pointcal/app/session_resume.hpp"
#include "pointcal/app/simulation_job.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/servo/session.hpp"
#include "pointcal/sim/safety_monitor.hpp"
#include "pointcal/sim/scenario.hpp"

namespace {

using namespace pointcal;

struct Interrupted {};  // thrown by the sink: the process "dies" right after a durable append

// Appends to the durable dataset and remembers what it acknowledged.
class SoakSink final : public servo::RecordSink {
 public:
  SoakSink(datasets::DatasetWriter writer, int die_after) : writer_(std::move(writer)), die_after_(die_after) {}
  void append(const records::Record& record) override {
    writer_.append(record);
    acknowledged.push_back(record);
    if (die_after_ > 0 && static_cast<int>(acknowledged.size()) == die_after_) throw Interrupted{};
  }
  void append_frame(const cv::Mat&, records::CameraFrame) override {}
  std::string save_record_image(const cv::Mat&, int) override { return {}; }
  std::vector<records::Record> acknowledged;

 private:
  datasets::DatasetWriter writer_;
  int die_after_;
};

// Every field of a record, in the shortest round-trip form the dataset writes.
std::string text_of(const records::Record& r) {
  YAML::Emitter out;
  out << YAML::Flow << YAML::BeginSeq << r.id << r.target;
  for (int i = 0; i < r.joints.size(); ++i) datasets::emit_double(out, r.joints[i]);
  for (const auto& [id, p] : r.psd) {
    out << id;
    for (double v : {p.x_mm, p.y_mm, p.intensity}) datasets::emit_double(out, v);
  }
  if (r.alignment) {
    out << r.alignment->moves << r.alignment->pose_index.value_or(-1);
    datasets::emit_double(out, r.alignment->seconds);
    for (double e : r.alignment->error_mm) datasets::emit_double(out, e);
    for (const auto& f : r.alignment->faults) out << f.kind << f.message;
  }
  out << YAML::EndSeq;
  return out.c_str();
}

struct Totals {
  int sessions = 0, completed = 0, interrupted = 0, resumed = 0, fixture_not_found = 0;
  int planned = 0, aligned = 0, acknowledged = 0, on_disk = 0, lost = 0, duplicated = 0;
  int commands = 0, unsafe = 0;
  std::map<std::string, int> injected, reported;
  double largest_servo_step = 0.0;
};

int arg_int(int argc, char** argv, const std::string& name, int fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (argv[i] == name) return std::stoi(argv[i + 1]);
  return fallback;
}

std::string arg_str(int argc, char** argv, const std::string& name, const std::string& fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (argv[i] == name) return argv[i + 1];
  return fallback;
}

// The soak's base scenario: the dual-PSD cell with `per_target` poses per target and every fault rate raised.
sim::Scenario soak_scenario(int per_target) {
  sim::Scenario base = sim::load_scenario(POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml");
  for (auto& [target, count] : base.session.poses_per_target) count = per_target;
  sim::FaultRates& f = base.world.faults;
  f.psd_dropout = 0.02;
  f.psd_spike = 0.02;
  f.tag_occluded = 0.1;
  f.false_tag = 0.05;
  f.second_spot = 0.05;
  f.frame_lost = 0.05;
  f.move_refused = 0.03;
  f.move_short = 0.03;
  base.world.per_pose_streams = true;
  return base;
}

// One run of session `s` (run 0, or run 1 resuming after an interruption) in a fresh world; true when it completed.
bool run_session_once(const sim::Scenario& scenario, const servo::CellModel& model, const datasets::Dataset& header,
                      const std::filesystem::path& dir, int s, int run, bool interrupt, Totals& t,
                      std::vector<records::Record>& acknowledged) {
  bool completed = false;
  auto world = sim::make_world(scenario);
  servo::SessionOptions options = app::session_options_from_scenario(scenario);
  sim::SafetyMonitorArm monitor(world->arm(), options.guard.max_servo_step_rad, options.guard.max_transfer_step_rad);
  std::unique_ptr<SoakSink> sink;
  if (run == 0) {
    sink = std::make_unique<SoakSink>(datasets::DatasetWriter::create(dir, header), interrupt ? 1 : 0);
  } else {
    datasets::DatasetWriter writer = datasets::DatasetWriter::resume(dir);
    app::apply_resume(app::resume_point(writer.dataset(), header, dir), options);
    sink = std::make_unique<SoakSink>(std::move(writer), 0);
    ++t.resumed;
  }
  servo::Session session(model, options);
  try {
    const auto summary = session.run({monitor, world->psds(), world->camera(), world->laser()}, *sink);
    completed = true;
    if (!summary.fixture_found) ++t.fixture_not_found;
    t.planned += summary.planned - summary.skipped;
    t.aligned += summary.aligned;
    for (const auto& [kind, n] : records::count_faults(summary.faults)) t.reported[kind] += n;
    t.largest_servo_step = std::max(t.largest_servo_step, summary.largest_servo_step_rad);
  } catch (const Interrupted&) {
    ++t.interrupted;
  }
  acknowledged.insert(acknowledged.end(), sink->acknowledged.begin(), sink->acknowledged.end());
  for (const auto& [kind, n] : world->injected_faults()) t.injected[kind] += n;
  t.commands += monitor.commands();
  t.unsafe += monitor.unsafe();
  for (const auto& v : monitor.violations()) std::fprintf(stderr, "soak: session %d: UNSAFE %s\n", s, v.c_str());
  return completed;
}

// Checks session `s`'s dataset on disk against what its sink acknowledged: poses recorded twice, records lost.
void check_on_disk(const std::filesystem::path& dir, const std::vector<records::Record>& acknowledged, int s,
                   Totals& t) {
  const datasets::Dataset on_disk = datasets::read_dataset(dir);
  t.acknowledged += static_cast<int>(acknowledged.size());
  t.on_disk += static_cast<int>(on_disk.records.size());
  std::map<int, int> per_pose;
  for (const auto& r : on_disk.records)
    ++per_pose[r.alignment && r.alignment->pose_index ? *r.alignment->pose_index : -1];
  for (const auto& [pose, n] : per_pose) {
    if (n > 1 || pose < 0) {
      t.duplicated += n - 1 + (pose < 0);
      std::fprintf(stderr, "soak: session %d: planned pose %d recorded %d times\n", s, pose, n);
    }
  }
  for (const auto& r : acknowledged) {
    bool found = false;
    for (const auto& d : on_disk.records) found = found || (d.id == r.id && text_of(d) == text_of(r));
    if (!found) {
      ++t.lost;
      std::fprintf(stderr, "soak: session %d: record %d acknowledged but not on disk as written\n", s, r.id);
    }
  }
}

// One soak session `s`: run it (and resume it after an interruption), then check and remove the dataset it left.
void soak_session(const sim::Scenario& base, int seed0, int s, int interrupt_every, const std::filesystem::path& root,
                  Totals& t) {
  sim::Scenario scenario = base;
  scenario.seed = static_cast<std::uint64_t>(seed0 + s);
  const std::filesystem::path dir = root / ("s" + std::to_string(s));
  std::filesystem::remove_all(dir);
  const servo::CellModel model{scenario.robot, scenario.laser, scenario.camera, scenario.fixture};
  const datasets::Dataset header = app::dataset_header_of(scenario);
  const bool interrupt = interrupt_every > 0 && s % interrupt_every == 0;
  ++t.sessions;
  std::vector<records::Record> acknowledged;
  bool completed = false;
  // Run 0, and after an interruption run 1 (resume): a fresh world and process state each time.
  for (int run = 0; run < 2 && !completed; ++run)
    completed = run_session_once(scenario, model, header, dir, s, run, interrupt, t, acknowledged);
  if (completed) ++t.completed;

  check_on_disk(dir, acknowledged, s, t);
  std::filesystem::remove_all(dir);
  if ((s + 1) % 25 == 0) std::fprintf(stderr, "soak: %d sessions\n", s + 1);
}

// Prints the soak's totals to stdout.
void print_totals(const Totals& t, int seed0, int sessions, int per_target) {
  int injected = 0, reported = 0;
  for (const auto& [k, n] : t.injected) injected += n;
  for (const auto& [k, n] : t.reported) reported += n;
  std::printf("soak_faults: %d sessions (seeds %d..%d, %d poses per target)\n", t.sessions, seed0, seed0 + sessions - 1,
              per_target);
  std::printf("  sessions completed:        %d (interrupted and resumed: %d; fixture not found: %d)\n", t.completed,
              t.resumed, t.fixture_not_found);
  std::printf("  poses planned / aligned:   %d / %d\n", t.planned, t.aligned);
  std::printf("  records acknowledged:      %d, on disk: %d\n", t.acknowledged, t.on_disk);
  std::printf("  records lost:              %d\n", t.lost);
  std::printf("  poses recorded twice:      %d\n", t.duplicated);
  std::printf("  commands / unsafe:         %d / %d (largest servo step %.4g rad)\n", t.commands, t.unsafe,
              t.largest_servo_step);
  std::printf("  faults injected:           %d\n", injected);
  for (const auto& [k, n] : t.injected) std::printf("    %-20s %d\n", k.c_str(), n);
  std::printf("  faults reported:           %d\n", reported);
  for (const auto& [k, n] : t.reported) std::printf("    %-20s %d\n", k.c_str(), n);
}

}  // namespace

int main(int argc, char** argv) {
  const int sessions = arg_int(argc, argv, "--sessions", 200);
  const int seed0 = arg_int(argc, argv, "--seed", 1);
  const int per_target = arg_int(argc, argv, "--poses-per-target", 1);
  const int interrupt_every = arg_int(argc, argv, "--interrupt-every", 3);
  const std::filesystem::path root =
      arg_str(argc, argv, "--dir", "/tmp/pointcal-soak-" + std::to_string(::getpid()));

  const sim::Scenario base = soak_scenario(per_target);
  Totals t;
  for (int s = 0; s < sessions; ++s) soak_session(base, seed0, s, interrupt_every, root, t);
  std::filesystem::remove_all(root);

  print_totals(t, seed0, sessions, per_target);
  return (t.lost == 0 && t.duplicated == 0 && t.unsafe == 0 && t.completed == t.sessions) ? 0 : 1;
}
