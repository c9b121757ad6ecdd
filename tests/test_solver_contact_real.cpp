// The real recordings (MUKCa's Franka Panda, /work/shared/real/mukca, MIT):
// fit `--model offsets` (offsets and ball centre) on one placement, judge on
// the others with the README's metric, computed by the URDF origin chain of
// panda_urdf_chain.hpp (not the solver's DH model). Prints the table of
// docs/CONTACT.md. Skipped when the data are not there (a clone without the
// shared folder); POINTCAL_MUKCA_DIR points elsewhere.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>

#include <gtest/gtest.h>

#include "panda_urdf_chain.hpp"
#include "pointcal/app/contact_job.hpp"
#include "pointcal/datasets/contact_import.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/solver/contact_calibration.hpp"
#include "pointcal/solver/contact_verdict.hpp"
#include "pointcal/datasets/calibrated_urdf.hpp"
#include "pointcal/datasets/urdf_robot.hpp"

#ifdef POINTCAL_HAVE_KDL_PARSER
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#endif

namespace {

namespace fs = std::filesystem;

fs::path data_dir() {
  const char* env = std::getenv("POINTCAL_MUKCA_DIR");
  return env ? fs::path(env) : fs::path("/work/shared/real/mukca/panda_2");
}

struct Model {
  Eigen::VectorXd delta = Eigen::VectorXd::Zero(7);
  Eigen::Vector3d tool = Eigen::Vector3d::Zero();
};

// The README's score of `group` under `model`, by the URDF chain.
pointcal::test::PlacementScore score(const pointcal::datasets::Dataset& dataset, const std::string& group,
                                     const Model& model) {
  std::map<std::string, std::vector<Eigen::Vector3d>> balls;
  for (const auto& record : dataset.records) {
    const auto& socket = dataset.contact->sockets[dataset.contact->socket_index(record.target)];
    if (socket.group != group) continue;
    balls[socket.id].push_back(pointcal::test::panda_urdf_ball_link(record.joints + model.delta) * model.tool);
  }
  std::vector<std::vector<Eigen::Vector3d>> per_socket;
  for (auto& [id, list] : balls) per_socket.push_back(list);
  return pointcal::test::score_placement(per_socket, 50.0);
}

// The contact problem of the placements in `groups` only.
pointcal::solver::ContactProblem problem_of(const pointcal::datasets::Dataset& all, const std::vector<std::string>& groups) {
  pointcal::datasets::Dataset part = all;
  part.records.clear();
  part.contact->sockets.clear();
  part.contact->distances.clear();
  auto in = [&](const std::string& g) { return std::find(groups.begin(), groups.end(), g) != groups.end(); };
  for (const auto& s : all.contact->sockets)
    if (in(s.group)) part.contact->sockets.push_back(s);
  for (const auto& d : all.contact->distances)
    if (in(all.contact->sockets[all.contact->socket_index(d.socket_a)].group)) part.contact->distances.push_back(d);
  for (const auto& r : all.records)
    if (part.contact->socket_index(r.target) >= 0) part.records.push_back(r);
  return pointcal::app::contact_problem_from_dataset(part, {});
}

// The 559 postures as `pointcal import-contacts` reads them for docs/CONTACT.md.
pointcal::datasets::Dataset recordings() {
  const auto robot = pointcal::datasets::load_robot_file(POINTCAL_SOURCE_DIR "/data/robots/panda-mdh.yaml");
  pointcal::datasets::ContactImportOptions import;
  import.tool_tolerance_mm = 10.0;
  import.socket_distance_mm = 50.0;
  import.joint_noise_rad = 1.0e-4;
  import.contact_noise_mm = 0.05;
  return pointcal::datasets::import_contact_folder(data_dir(), robot, import);
}

// The placements (socket groups) in the order of the sockets.
std::vector<std::string> placements(const pointcal::datasets::Dataset& dataset) {
  std::vector<std::string> groups;
  for (const auto& s : dataset.contact->sockets)
    if (groups.empty() || groups.back() != s.group) groups.push_back(s.group);
  return groups;
}

TEST(ContactRealPanda, FitOnePlacementJudgeOnTheOthers) {
  if (!fs::is_directory(data_dir())) GTEST_SKIP() << "no recordings at " << data_dir();
  const auto dataset = recordings();
  ASSERT_EQ(dataset.records.size(), 559u);
  const std::vector<std::string> groups = placements(dataset);
  ASSERT_EQ(groups.size(), 9u);

  // The best offsets and ball centre can do on these data: fit on all, judge on all.
  const auto all = pointcal::solver::calibrate_contacts(problem_of(dataset, groups));
  ASSERT_TRUE(all.converged);
  const Model best{all.offsets_rad, all.tool_point_tip_mm};
  std::printf("\n| placement | nominal | offsets, train | offsets, held out (mean over the other 8) | "
              "all-fit (best in-sample) | distance error nominal / held out / all-fit | ball centre only, held out |\n"
              "|---|---|---|---|---|---|---|\n");
  double nominal_sum = 0, held_sum = 0, best_sum = 0, train_sum = 0, ball_sum = 0;
  for (const std::string& train : groups) {
    const auto fit = pointcal::solver::calibrate_contacts(problem_of(dataset, {train}));
    ASSERT_TRUE(fit.converged) << train;
    const Model model{fit.offsets_rad, fit.tool_point_tip_mm};
    // The solver's own scatter of the training sockets equals the URDF chain's (same records, same parameters).
    const auto train_score = score(dataset, train, model);
    double solver_scatter = 0;
    int solver_records = 0;
    for (const auto& s : fit.sockets) {
      solver_scatter += s.mean_distance_mm * s.records;
      solver_records += s.records;
    }
    EXPECT_NEAR(solver_scatter / solver_records, train_score.consistency_mm, 1e-6) << train;
    double held = 0, held_distance = 0;
    for (const std::string& other : groups) {
      if (other == train) continue;
      const auto s = score(dataset, other, model);
      held += s.consistency_mm / 8.0;
      held_distance += s.distance_error_mm / 8.0;
    }
    // The ball centre alone (every offset held at 0): what the offsets add.
    pointcal::solver::ContactOptions ball_only;
    ball_only.fixed_joints = {0, 1, 2, 3, 4, 5, 6};
    const auto ball_fit = pointcal::solver::calibrate_contacts(problem_of(dataset, {train}), ball_only);
    ASSERT_TRUE(ball_fit.converged) << train;
    double ball_held = 0;
    for (const std::string& other : groups)
      if (other != train) ball_held += score(dataset, other, Model{Eigen::VectorXd::Zero(7), ball_fit.tool_point_tip_mm}).consistency_mm / 8.0;
    const auto nominal = score(dataset, train, Model{});
    const auto in_sample = score(dataset, train, best);
    std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %.3f / %.3f / %.3f | %.3f |\n", train.c_str(), nominal.consistency_mm,
                train_score.consistency_mm, held, in_sample.consistency_mm, nominal.distance_error_mm, held_distance,
                in_sample.distance_error_mm, ball_held);
    ball_sum += ball_held / 9.0;
    nominal_sum += nominal.consistency_mm / 9.0;
    held_sum += held / 9.0;
    best_sum += in_sample.consistency_mm / 9.0;
    train_sum += train_score.consistency_mm / 9.0;
  }
  std::printf("| mean | %.3f | %.3f | %.3f | %.3f | | %.3f |\n", nominal_sum, train_sum, held_sum, best_sum, ball_sum);
  std::printf("all-fit: delta [");
  for (int i = 0; i < 7; ++i) std::printf("%s%.5f", i ? ", " : "", all.offsets_rad[i]);
  std::printf("] rad, ball centre [%.3f, %.3f, %.3f] mm, gauges", all.tool_point_tip_mm.x(), all.tool_point_tip_mm.y(),
              all.tool_point_tip_mm.z());
  for (const auto& g : all.gauges) std::printf(" %s", g.c_str());
  std::printf(", reduced chi2 %.1f\n", all.reduced_chi2);
  EXPECT_GT(nominal_sum, 1.0);      // the README: several mm with the nominal model
  EXPECT_LT(held_sum, nominal_sum); // offsets and ball centre help held out
  EXPECT_LE(best_sum, held_sum);
  EXPECT_LT(held_sum, ball_sum);    // the offsets add to the ball centre held out
}

TEST(ContactRealPanda, LeaveOnePlacementOutAgainstTheAllPlacementsFit) {
  // Offsets and ball centre fitted on eight placements, judged on the ninth
  // (the README's metric, by the URDF chain), against the all-placements fit
  // on that placement: the best offsets and ball centre can do there.
  if (!fs::is_directory(data_dir())) GTEST_SKIP() << "no recordings at " << data_dir();
  const auto dataset = recordings();
  const std::vector<std::string> groups = placements(dataset);
  ASSERT_EQ(groups.size(), 9u);
  const auto all = pointcal::solver::calibrate_contacts(problem_of(dataset, groups));
  ASSERT_TRUE(all.converged);
  const Model best{all.offsets_rad, all.tool_point_tip_mm};
  std::printf("\n| held out | fitted on the other 8, on it | all-placements fit, on it | ratio |\n|---|---|---|---|\n");
  double held_sum = 0, best_sum = 0;
  for (const std::string& out : groups) {
    std::vector<std::string> others;
    for (const std::string& g : groups)
      if (g != out) others.push_back(g);
    const auto fit = pointcal::solver::calibrate_contacts(problem_of(dataset, others));
    ASSERT_TRUE(fit.converged) << out;
    const double held = score(dataset, out, Model{fit.offsets_rad, fit.tool_point_tip_mm}).consistency_mm;
    const double in_sample = score(dataset, out, best).consistency_mm;
    std::printf("| %s | %.3f | %.3f | %.3f |\n", out.c_str(), held, in_sample, held / in_sample);
    held_sum += held / 9.0;
    best_sum += in_sample / 9.0;
  }
  std::printf("| **mean** | **%.3f** | **%.3f** | **%.3f** |\n", held_sum, best_sum, held_sum / best_sum);
  EXPECT_LT(held_sum, 1.05 * best_sum);  // issue 19: within 5 % of the best offsets and ball centre can do
}

}  // namespace

namespace {

#ifdef POINTCAL_HAVE_KDL_PARSER
// The ball (tip link) of a calibrated.urdf at raw readings, by KDL.
struct UrdfBall {
  KDL::Chain chain;
  explicit UrdfBall(const std::string& text) {
    KDL::Tree tree;
    if (!kdl_parser::treeFromString(text, tree) || !tree.getChain("panda_link0", "ball_link", chain))
      throw std::runtime_error("calibrated.urdf: no chain panda_link0 -> ball_link");
  }
  Eigen::Vector3d operator()(const Eigen::VectorXd& q) const {
    KDL::ChainFkSolverPos_recursive fk(chain);
    KDL::JntArray jq(chain.getNrOfJoints());
    for (unsigned i = 0; i < jq.rows(); ++i) jq(i) = q[i];
    KDL::Frame f;
    fk.JntToCart(jq, f);
    return 1000.0 * Eigen::Vector3d(f.p.x(), f.p.y(), f.p.z());
  }
};

pointcal::test::PlacementScore urdf_score(const pointcal::datasets::Dataset& dataset, const std::string& group,
                                          const UrdfBall& ball) {
  std::map<std::string, std::vector<Eigen::Vector3d>> balls;
  for (const auto& record : dataset.records) {
    const auto& socket = dataset.contact->sockets[dataset.contact->socket_index(record.target)];
    if (socket.group == group) balls[socket.id].push_back(ball(record.joints));
  }
  std::vector<std::vector<Eigen::Vector3d>> per_socket;
  for (auto& [id, list] : balls) per_socket.push_back(list);
  return pointcal::test::score_placement(per_socket, 50.0);
}

// `--model full` and `--model offsets` (default priors of calibrate: 1 mm,
// 0.005 rad) on each placement alone, the robot read from MUKCa's own URDF,
// judged on the other eight through the calibrated.urdf each writes, read by
// KDL (nothing of the solver's model). Prints docs/CONTACT.md's second table.
TEST(ContactRealPanda, FullModelJudgedThroughCalibratedUrdf) {
  const fs::path urdf = fs::path(data_dir()).parent_path() / "urdf" / "panda.urdf";
  if (!fs::is_directory(data_dir()) || !fs::exists(urdf)) GTEST_SKIP() << "no recordings at " << data_dir();
  const auto robot = pointcal::datasets::read_urdf_robot(urdf, "panda_link0", "ball_link", "Franka Panda");
  pointcal::datasets::ContactImportOptions import;
  import.tool_tolerance_mm = 10.0;
  import.socket_distance_mm = 50.0;
  import.joint_noise_rad = 1.0e-4;
  import.contact_noise_mm = 0.05;
  const auto dataset = pointcal::datasets::import_contact_folder(data_dir(), robot, import);
  std::vector<std::string> groups;
  for (const auto& s : dataset.contact->sockets)
    if (groups.empty() || groups.back() != s.group) groups.push_back(s.group);
  auto fit = [&](const std::vector<std::string>& g, bool full) {
    auto problem = problem_of(dataset, g);
    pointcal::solver::ContactOptions options;
    options.full_model = full;
    if (full) {
      problem.link_tolerance_mm = 1.0;
      problem.link_tolerance_rad = 0.005;
    }
    const auto r = pointcal::solver::calibrate_contacts(problem, options);
    EXPECT_TRUE(r.converged) << (full ? "full " : "offsets ") << g.front();
    return std::pair{r, UrdfBall(pointcal::datasets::calibrated_urdf_of(robot, r.offsets_rad, r.origin_corrections,
                                                                        r.tool_point_tip_mm))};
  };
  const UrdfBall nominal(pointcal::datasets::calibrated_urdf_of(robot, Eigen::VectorXd::Zero(7)));
  // The floor of the held-out column: the full model fitted on all nine
  // placements, scored in sample on each. No model of the arm's geometry
  // fitted on one placement can be expected to score the other eight better.
  const auto [all, all_ball] = fit(groups, true);
  std::map<std::string, double> floor_mm;
  for (const std::string& g : groups) floor_mm[g] = urdf_score(dataset, g, all_ball).consistency_mm;
  std::printf("\n| fitted on | nominal | offsets train | offsets held out | full train | full held out | "
              "floor: all-placements full fit on the other 8 | full reduced chi2 | "
              "distance error held out: offsets / full |\n|---|---|---|---|---|---|---|---|---|\n");
  double sums[6] = {0, 0, 0, 0, 0, 0};
  int full_worse = 0;
  for (const std::string& train : groups) {
    const auto [offsets, offsets_ball] = fit({train}, false);
    const auto [full, full_ball] = fit({train}, true);
    double held[3] = {0, 0, 0}, distance[2] = {0, 0};
    for (const std::string& other : groups) {
      if (other == train) continue;
      const auto a = urdf_score(dataset, other, offsets_ball), b = urdf_score(dataset, other, full_ball);
      held[0] += a.consistency_mm / 8.0;
      held[1] += b.consistency_mm / 8.0;
      held[2] += floor_mm[other] / 8.0;
      distance[0] += a.distance_error_mm / 8.0;
      distance[1] += b.distance_error_mm / 8.0;
    }
    const double row[6] = {urdf_score(dataset, train, nominal).consistency_mm,
                           urdf_score(dataset, train, offsets_ball).consistency_mm, held[0],
                           urdf_score(dataset, train, full_ball).consistency_mm, held[1], held[2]};
    for (int k = 0; k < 6; ++k) sums[k] += row[k] / 9.0;
    full_worse += held[1] > held[0];
    // A fit on one placement does not score the others better than the fit on all of them does in sample.
    EXPECT_GT(held[1], held[2]) << train;
    std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.2f | %.3f / %.3f |\n", train.c_str(), row[0], row[1],
                row[2], row[3], row[4], row[5], full.reduced_chi2, distance[0], distance[1]);
    // The solver's own scatter of the training sockets is the KDL chain's: calibrated.urdf is the fitted model.
    double scatter = 0;
    int records = 0;
    for (const auto& s : full.sockets) scatter += s.mean_distance_mm * s.records, records += s.records;
    EXPECT_NEAR(scatter / records, row[3], 1e-6) << train;
  }
  std::printf("| **mean** | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | | |\n", sums[0], sums[1], sums[2], sums[3], sums[4],
              sums[5]);
  double in_sample = 0, in_sample_but_high = 0;
  for (const std::string& g : groups) {
    in_sample += floor_mm[g] / 9.0;
    if (g != "high") in_sample_but_high += floor_mm[g] / 8.0;
  }
  std::printf("full model fitted on all nine placements, in sample: %.3f mm (%.3f mm without high), reduced chi2 "
              "%.2f; full held out worse than offsets on %d of 9 placements\n",
              in_sample, in_sample_but_high, all.reduced_chi2, full_worse);
  // All placements, as `pointcal calibrate` judges them at 0.15 mm play:
  // postures set aside, then each placement left out in turn (the job's
  // held-out comparison), on the kept postures and on all of them.
  auto every = problem_of(dataset, groups);
  every.contact_noise_mm = 0.15;
  every.link_tolerance_mm = 1.0;
  every.link_tolerance_rad = 0.005;
  pointcal::solver::ContactOptions full_options;
  full_options.full_model = true;
  const auto checked = pointcal::solver::calibrate_contacts_with_verdict(every, full_options);
  const auto kept = pointcal::solver::compare_held_out(checked.problem, full_options);
  const auto raw = pointcal::solver::compare_held_out(every, full_options);
  std::printf("all placements at 0.15 mm play: %s, %zu of %zu postures set aside, reduced chi2 %.2f; leave one "
              "placement out (%d folds): full %.3f mm, offsets %.3f mm on the kept postures; full %.3f mm, offsets "
              "%.3f mm on all postures (none set aside)\n",
              checked.accepted ? "accepted" : "rejected", checked.outliers.size(), every.records.size(),
              checked.result.reduced_chi2, kept.folds, kept.full_mm, kept.offsets_mm, raw.full_mm, raw.offsets_mm);
  EXPECT_TRUE(checked.accepted) << checked.rejection;
  EXPECT_EQ(kept.scheme, "placements");
  EXPECT_LT(kept.full_mm, 0.35);
  EXPECT_LT(raw.full_mm, raw.offsets_mm);
  EXPECT_LT(sums[4], sums[2]);  // the full model generalises better than the offsets on this arm
  EXPECT_LT(in_sample, 0.5);
}
#endif

}  // namespace
