// Interrupted and resumed simulated sessions against an uninterrupted one of
// the same scenario and seed. The process is killed (fork + exec of the real
// `pointcal simulate`, SIGKILL once the dataset holds a record, then at a
// seeded random moment) or aborted in-process after k records; `--resume`
// then continues. Required: the records written before the interruption are
// untouched and equal, bit for bit, to the uninterrupted run's records of
// the same planned poses (the run up to there is the same run); no planned
// pose is recorded twice; ids are unique; every planned pose not recorded
// before was attempted again; and poses recorded in both runs after the
// interruption are of the same target and aligned in both (the resumed
// session's model is refined from fewer beams, so not bit for bit).
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include "command_runner.hpp"
#include "pointcal/app/simulation_job.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/sim/scenario.hpp"

namespace {

using namespace pointcal;
namespace fs = std::filesystem;

const std::string& kPointcal = test::pointcal_binary();

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("pointcal-resume-" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d.parent_path());
  return d;
}

// The default scenario with 4 poses (seconds, not minutes).
fs::path short_scenario() {
  static const fs::path file = [] {
    std::ifstream in(POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto at = text.find("poses_per_target: {");
    const auto end = at == std::string::npos ? at : text.find('}', at);
    if (end == std::string::npos) throw std::runtime_error("default scenario changed: update the test");
    text.replace(at, end + 1 - at, "poses_per_target: {A: 2, B: 1, P: 2}");
    text += "\nsim: {per_pose_streams: true}\n";  // each pose its own noise stream: resumed poses meet the same draws
    const fs::path f = scratch("short").string() + ".yaml";
    std::ofstream(f) << text;
    return f;
  }();
  return file;
}

int pose_of(const records::Record& r) { return r.alignment && r.alignment->pose_index ? *r.alignment->pose_index : -1; }

std::string text_of(const datasets::Dataset& d, const records::Record& r) {
  datasets::Dataset one = d;
  one.records = {r};
  one.frames.clear();
  one.T_base_fixture_estimate.reset();
  return datasets::dataset_to_yaml(one);
}

/// Exit status of `pointcal ARGS` (-1 when killed by a signal).
int run_pointcal(const std::vector<std::string>& args) {
  const test::CommandOutcome r = test::run_pointcal(args, 300.0);
  return r.exited ? r.status : -1;
}

// Starts `pointcal simulate`, kills it with SIGKILL once dataset.yaml holds
// at least one record and a further `extra_ms`; returns whether it was killed
// (false: it finished first).
bool simulate_and_kill(const fs::path& out, int extra_ms) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::freopen("/dev/null", "w", stderr);
    const std::string scenario = short_scenario().string(), dir = out.string();
    ::execl(kPointcal.c_str(), kPointcal.c_str(), "simulate", "--scenario", scenario.c_str(), "--out", dir.c_str(),
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (::waitpid(pid, &status, WNOHANG) == pid) return false;
    try {
      if (fs::exists(out / "dataset.yaml") && !datasets::read_dataset(out).records.empty()) break;
    } catch (const datasets::FileError&) {
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(extra_ms));
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  return WIFSIGNALED(status);
}

struct Reference {
  datasets::Dataset dataset;
  std::map<int, records::Record> by_pose;
  int planned = 0;
};

const Reference& uninterrupted() {
  static const Reference ref = [] {
    Reference r;
    const fs::path out = scratch("uninterrupted");
    EXPECT_EQ(run_pointcal({"simulate", "--scenario", short_scenario().string(), "--out", out.string()}), 0);
    r.dataset = datasets::read_dataset(out);
    for (const auto& rec : r.dataset.records) r.by_pose[pose_of(rec)] = rec;
    r.planned = 5;
    return r;
  }();
  return ref;
}

void expect_resumed_matches(const datasets::Dataset& before, const datasets::Dataset& after) {
  const Reference& ref = uninterrupted();
  // What was on disk is still there, unchanged, first.
  ASSERT_GE(after.records.size(), before.records.size());
  for (std::size_t i = 0; i < before.records.size(); ++i)
    EXPECT_EQ(text_of(after, after.records[i]), text_of(after, before.records[i])) << "record " << i << " changed";
  // Up to the interruption it is the same run: bit-identical to the uninterrupted run's records.
  for (const auto& r : before.records) {
    ASSERT_TRUE(ref.by_pose.count(pose_of(r))) << "pose " << pose_of(r) << " recorded only when interrupted";
    EXPECT_EQ(text_of(after, r), text_of(after, ref.by_pose.at(pose_of(r))));
  }
  std::set<int> ids, poses;
  for (const auto& r : after.records) {
    EXPECT_TRUE(ids.insert(r.id).second) << "duplicate id " << r.id;
    EXPECT_TRUE(poses.insert(pose_of(r)).second) << "pose " << pose_of(r) << " recorded twice";
    EXPECT_GE(pose_of(r), 0);
    EXPECT_LT(pose_of(r), ref.planned);
  }
  // Poses recorded after the interruption in both runs: the same target, aligned in both (the
  // resumed session refines its model from fewer beams, so its joints may take another branch).
  for (const auto& r : after.records) {
    const auto it = ref.by_pose.find(pose_of(r));
    if (it == ref.by_pose.end()) continue;
    EXPECT_EQ(r.target, it->second.target);
    for (const auto& [id, reading] : r.psd)
      EXPECT_LT(std::max(std::abs(reading.x_mm), std::abs(reading.y_mm)), 0.05) << "pose " << pose_of(r) << " " << id;
  }
}

TEST(SimulateResume, KilledWithSigkillAndResumedLosesAndDuplicatesNothing) {
  std::mt19937 rng(9);
  ASSERT_GT(uninterrupted().dataset.records.size(), 1u) << "the reference needs records to compare";
  int killed = 0;
  for (int trial = 0; trial < 3; ++trial) {
    const fs::path out = scratch("killed" + std::to_string(trial));
    const int extra_ms = std::uniform_int_distribution<int>(0, 400)(rng);
    if (!simulate_and_kill(out, extra_ms)) continue;  // finished before the kill: nothing to resume
    ++killed;
    const datasets::Dataset before = datasets::read_dataset(out);
    EXPECT_EQ(run_pointcal({"simulate", "--scenario", short_scenario().string(), "--resume", out.string()}), 0);
    expect_resumed_matches(before, datasets::read_dataset(out));
    // Resuming a finished session records nothing more.
    const datasets::Dataset done = datasets::read_dataset(out);
    run_pointcal({"simulate", "--scenario", short_scenario().string(), "--resume", out.string()});
    const datasets::Dataset again = datasets::read_dataset(out);
    std::set<int> p0, p1;
    for (const auto& r : done.records) p0.insert(pose_of(r));
    for (const auto& r : again.records) p1.insert(pose_of(r));
    EXPECT_TRUE(std::includes(p1.begin(), p1.end(), p0.begin(), p0.end()));
    EXPECT_EQ(again.records.size(), p1.size());
  }
  EXPECT_GE(killed, 1) << "no run was killed mid-session";
}

TEST(SimulateResume, AbortedAfterKRecordsInProcessAndResumed) {
  const sim::Scenario scenario = sim::load_scenario(short_scenario());
  for (int k : {1, 2}) {
    const fs::path out = scratch("aborted" + std::to_string(k));
    app::SimulationJobOptions options;
    int records = 0;
    options.progress = [&](const servo::PoseProgress& p) {
      if (p.stage == "aligned" && ++records == k) throw std::runtime_error("injected abort");
    };
    EXPECT_THROW(app::run_simulation_job(scenario, out, options), std::runtime_error);
    const datasets::Dataset before = datasets::read_dataset(out);
    ASSERT_EQ(static_cast<int>(before.records.size()), k);
    app::SimulationJobOptions resume;
    resume.resume = true;
    const app::SimulationJob job = app::run_simulation_job(scenario, out, resume);
    EXPECT_EQ(job.records_before, k);
    EXPECT_EQ(job.summary.skipped, k);
    EXPECT_EQ(job.summary.planned, uninterrupted().planned);
    EXPECT_EQ(static_cast<int>(job.summary.poses.size()), uninterrupted().planned - k);  // all the others attempted
    expect_resumed_matches(before, datasets::read_dataset(out));
  }
}

TEST(SimulateResume, ADatasetOfAnotherSeedOrScenarioIsRefused) {
  const fs::path out = scratch("other");
  app::SimulationJobOptions options;
  int records = 0;
  options.progress = [&](const servo::PoseProgress& p) {
    if (p.stage == "aligned" && ++records == 1) throw std::runtime_error("injected abort");
  };
  sim::Scenario scenario = sim::load_scenario(short_scenario());
  EXPECT_THROW(app::run_simulation_job(scenario, out, options), std::runtime_error);
  app::SimulationJobOptions resume;
  resume.resume = true;
  sim::Scenario other_seed = scenario;
  other_seed.seed = 77;
  try {
    app::run_simulation_job(other_seed, out, resume);
    ADD_FAILURE() << "resumed with another seed";
  } catch (const datasets::FileError& e) {
    EXPECT_NE(std::string(e.what()).find("seed 1"), std::string::npos) << e.what();
  }
  sim::Scenario other_truth = scenario;
  other_truth.truth.joint_offsets_rad[2] += 1e-3;
  try {
    app::run_simulation_job(other_truth, out, resume);
    ADD_FAILURE() << "resumed with another truth";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ground_truth"), std::string::npos) << e.what();
  }
  EXPECT_EQ(datasets::read_dataset(out).records.size(), 1u);  // refused: nothing written
}

}  // namespace
