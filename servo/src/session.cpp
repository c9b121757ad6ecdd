#include "pointcal/servo/session.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "pointcal/servo/cell_refinement.hpp"
#include "pointcal/vision/camera_geometry.hpp"
#include "pointcal/vision/tag_detector.hpp"

namespace pointcal::servo {

const char* to_string(PoseResult result) {
  switch (result) {
    case PoseResult::aligned: return "aligned";
    case PoseResult::ik_failure: return "IK failure";
    case PoseResult::guard_refused: return "command refused by the arm guard";
    case PoseResult::spot_not_found: return "laser spot not found";
    case PoseResult::psd_not_lit: return "first PSD not lit";
    case PoseResult::psd_lost: return "PSD lost";
    case PoseResult::diverged: return "diverged";
    case PoseResult::not_converged: return "not converged";
    case PoseResult::joint_limit: return "joint limit";
    case PoseResult::model_failed: return "model failed";
    case PoseResult::device_fault: return "device fault";
  }
  return "?";
}

namespace {

std::string fmt(double v, int precision = 4) {
  if (v == 0.0) v = 0.0;  // no "-0" in messages
  std::ostringstream s;
  s.precision(precision);
  s << v;
  return s.str();
}

// The pose in words, for messages: target, distance and roll.
std::string pose_description(const kinematics::Target& target, const PlannedPose& planned) {
  std::ostringstream where;
  where << "target " << target.id << " at " << fmt(planned.distance_mm) << " mm, roll " << fmt(planned.roll_rad)
        << " rad";
  return where.str();
}

// A device that kept failing during a pose: the pose is given up with this message.
struct PoseAbort {
  PoseResult result;
  std::string message;
};

// The pose in progress: what the steps of Run::align share.
struct PoseRun {
  int index;
  const PlannedPose& planned;
  const kinematics::Target& target;
  int moves0;
  double seconds0;
  std::string where;  // pose_description
  PoseOutcome outcome;
};

// One run of the session: devices, guard, the fixture estimate and the summary.
class Run {
 public:
  Run(const CellModel& model, const SessionOptions& options, Devices devices, RecordSink& sink,
      const ProgressCallback& progress)
      : model_(model), o_(options), d_(devices), guard_(devices.arm, options.guard, &faults_), sink_(sink),
        progress_(progress), detector_(model.fixture), next_record_id_(options.first_record_id) {
    add_listener(dynamic_cast<PoseListener*>(&devices.arm));
    add_listener(dynamic_cast<PoseListener*>(&devices.psds));
    add_listener(dynamic_cast<PoseListener*>(&devices.camera));
    add_listener(dynamic_cast<PoseListener*>(&devices.laser));
  }

  SessionSummary run() {
    d_.laser.set_on(false);
    if (o_.initial_T_base_fixture) {
      estimate_.T_base_fixture = *o_.initial_T_base_fixture;
      summary_.fixture_found = true;
      first_sighting_moves_ = guard_.moves();
    } else if (!localise()) {
      return finish();
    }
    summary_.T_base_fixture = estimate_.T_base_fixture;
    const PosePlan plan = o_.planner ? o_.planner(model_, estimate_.T_base_fixture, guard_.current())
                                     : plan_poses(model_, estimate_.T_base_fixture, guard_.current(), o_.plan);
    summary_.plan_messages = plan.messages;
    summary_.planned = static_cast<int>(plan.poses.size());
    for (std::size_t i = 0; i < plan.poses.size(); ++i) {
      if (o_.skip_poses.count(static_cast<int>(i))) {
        ++summary_.skipped;
        continue;
      }
      for (PoseListener* listener : listeners_) listener->pose_started(static_cast<int>(i));
      const std::size_t mark = faults_.mark();
      const int moves0 = guard_.moves();
      const double seconds0 = guard_.seconds();
      PoseOutcome outcome;
      try {
        outcome = align(static_cast<int>(i), static_cast<int>(plan.poses.size()), plan.poses[i], mark);
      } catch (const PoseAbort& abort) {
        outcome = PoseOutcome{};
        outcome.pose_index = static_cast<int>(i);
        outcome.target = model_.fixture.targets[static_cast<std::size_t>(plan.poses[i].target_index)].id;
        outcome = fail(outcome, abort.result, abort.message, moves0, seconds0);
      }
      outcome.faults = faults_.since(mark);
      report(outcome.pose_index, outcome.target, outcome.result == PoseResult::aligned ? "aligned" : "failed",
             outcome.fine_steps, outcome.final_error_mm, outcome.message);
      summary_.aligned += outcome.result == PoseResult::aligned;
      summary_.poses.push_back(std::move(outcome));
    }
    d_.laser.set_on(false);
    return finish();
  }

 private:
  SessionSummary finish() {
    summary_.faults = faults_.events();
    summary_.T_base_fixture = servo_T_base_fixture();
    summary_.moves = guard_.moves();
    summary_.moves_after_first_sighting = first_sighting_moves_ ? guard_.moves() - *first_sighting_moves_ : 0;
    summary_.seconds = guard_.seconds();
    summary_.guard_refusals = guard_.refused();
    summary_.largest_servo_step_rad = guard_.largest_servo_step();
    return summary_;
  }

  void report(int index, const std::string& target, const std::string& stage, int iterations,
              std::optional<double> residual, const std::string& message = {}) {
    if (!progress_) return;
    progress_(PoseProgress{index, summary_.planned, target, stage, iterations, residual, message});
  }

  // What the servo steers by: the model refined from the aligned beams once there are any.
  const CellModel& servo_model() const { return refined_ ? refined_->model : model_; }
  Eigen::Isometry3d servo_T_base_fixture() const {
    return refined_ ? refined_->T_base_fixture : estimate_.T_base_fixture;
  }

  void add_listener(PoseListener* listener) {
    if (listener && std::find(listeners_.begin(), listeners_.end(), listener) == listeners_.end())
      listeners_.push_back(listener);
  }

  // One frame; a lost frame (DeviceRefusal) is a fault and is grabbed again.
  cv::Mat grab(bool laser_on) {
    if (d_.laser.is_on() != laser_on) d_.laser.set_on(laser_on);
    cv::Mat image;
    for (int attempt = 0;; ++attempt) {
      try {
        image = d_.camera.grab();
        break;
      } catch (const DeviceRefusal& e) {
        faults_.note(records::fault_kind::frame_lost, std::string("camera frame lost: ") + e.what());
        if (attempt >= o_.max_frame_retries)
          throw PoseAbort{PoseResult::device_fault, "the camera lost " + std::to_string(attempt + 1) + " frames in a row"};
      }
    }
    if (sink_.wants_images()) sink_.append_frame(image, records::CameraFrame{"", guard_.current(), laser_on});
    return image;
  }

  // Tries one view; on success adds it to the fused estimate.
  bool try_view(const Eigen::VectorXd& q, std::string& why) {
    if (!guard_.move(q, MoveKind::transfer)) {
      why = "view refused: " + guard_.last_refusal();
      return false;
    }
    ++summary_.views_tried;
    cv::Mat image;
    try {
      image = grab(false);
    } catch (const PoseAbort& abort) {
      why = abort.message;
      return false;
    }
    auto view = checked_view(image, &why);
    if (!view) return false;
    if (!first_sighting_moves_) first_sighting_moves_ = guard_.moves();
    views_.push_back(std::move(*view));
    return true;
  }

  bool localise() {
    std::vector<std::string> failures;
    for (const auto& q_view : o_.view_joints) {
      std::string why;
      if (try_view(q_view, why)) continue;
      failures.push_back(why);
      // A small search around the view that saw nothing.
      bool found = false;
      int tried = 0;
      for (Eigen::Index j = 0; j < q_view.size() && !found && tried < o_.max_search_views; ++j)
        for (double sign : {1.0, -1.0}) {
          if (found || tried >= o_.max_search_views) break;
          Eigen::VectorXd q = q_view;
          q[j] += sign * o_.search_step_rad;
          const auto& lim = guard_.limits()[static_cast<std::size_t>(j)];
          if (q[j] < lim.first || q[j] > lim.second) continue;
          ++tried;
          found = try_view(q, why);
        }
    }
    summary_.views_used = static_cast<int>(views_.size());
    if (views_.empty()) {
      summary_.fixture_found = false;
      summary_.fixture_message = "tags not found: no fixture tag seen from " + std::to_string(summary_.views_tried) +
                                 " views" + (failures.empty() ? "" : " (" + failures.front() + ")");
      return false;
    }
    estimate_ = fuse_fixture_views(views_);
    summary_.fixture_found = true;
    return true;
  }

  // The view of one frame, noting what the frame shows wrong: tags the fit
  // refused, and tags its pose puts well inside the image that were not seen.
  std::optional<FixtureView> checked_view(const cv::Mat& image, std::string* why) {
    std::vector<vision::TagRejection> refused;
    const auto detections = detector_.detect(image, &refused);
    const auto pose = vision::estimate_fixture_pose(model_.camera, model_.fixture, detections);
    for (const auto& r : pose.tags_rejected)
      faults_.note(records::fault_kind::tag_rejected, "tag " + std::to_string(r.id) + " refused by the pose fit: " + r.reason);
    // An id decoded more than once: a false tag somewhere (the detector refuses every copy).
    std::set<int> doubled;
    for (const auto& r : refused)
      if (std::count_if(refused.begin(), refused.end(), [&](const auto& o) { return o.id == r.id; }) > 1 &&
          doubled.insert(r.id).second)
        faults_.note(records::fault_kind::tag_rejected, "tag " + std::to_string(r.id) + " refused: " + r.reason);
    if (pose.status == vision::PoseStatus::ok) {
      for (const auto& tag : model_.fixture.tags) {
        const bool seen = doubled.count(tag.id) ||
                          std::any_of(detections.begin(), detections.end(), [&](const auto& d) { return d.id == tag.id; });
        if (!seen && tag_expected(pose.T_camera_fixture, tag))
          faults_.note(records::fault_kind::tag_missing, "tag " + std::to_string(tag.id) + " in view but not detected");
      }
    }
    return fixture_view(model_, guard_.current(), pose, o_.fusion, why);
  }

  bool tag_expected(const Eigen::Isometry3d& T_camera_fixture, const kinematics::FixtureTag& tag) const {
    const Eigen::Isometry3d T_camera_tag = T_camera_fixture * tag.T_fixture_tag;
    // Facing the camera: the tag's z axis points back toward it.
    if (T_camera_tag.linear().col(2).dot(T_camera_tag.translation()) >= 0) return false;
    const double h = 0.5 * tag.size_mm;
    Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
    for (const Eigen::Vector3d& c : {Eigen::Vector3d(-h, -h, 0), Eigen::Vector3d(h, -h, 0), Eigen::Vector3d(h, h, 0),
                                     Eigen::Vector3d(-h, h, 0)}) {
      const auto px = vision::project_fixture_point(model_.camera, T_camera_tag, c);
      if (!px) return false;
      lo = lo.cwiseMin(*px);
      hi = hi.cwiseMax(*px);
    }
    const double m = o_.tag_expected_margin_px;
    return lo.x() >= m && lo.y() >= m && hi.x() <= model_.camera.width_px - 1 - m &&
           hi.y() <= model_.camera.height_px - 1 - m && (hi - lo).minCoeff() >= o_.min_tag_px;
  }

  using PsdMap = std::map<std::string, std::optional<records::PsdReading>>;

  bool agree(const std::optional<records::PsdReading>& a, const std::optional<records::PsdReading>& b) const {
    if (a.has_value() != b.has_value()) return false;
    return !a || (std::abs(a->x_mm - b->x_mm) <= o_.psd_agreement_mm && std::abs(a->y_mm - b->y_mm) <= o_.psd_agreement_mm);
  }

  // Two reads that agree; otherwise more (up to five) until, PSD by PSD, two
  // agree: the first agreeing pair decides, every read that disagrees with it
  // is a fault. A PSD on which no two agree counts as dark (psd_unstable).
  PsdMap confirmed_read() {
    std::vector<PsdMap> reads{d_.psds.read(), d_.psds.read()};
    auto get = [](const PsdMap& m, const std::string& id) {
      const auto it = m.find(id);
      return it == m.end() ? std::optional<records::PsdReading>{} : it->second;
    };
    std::set<std::string> ids;
    // Per PSD: the index of the first read in an agreeing pair, or -1.
    auto decide = [&](const std::string& id) {
      for (std::size_t i = 0; i < reads.size(); ++i)
        for (std::size_t j = i + 1; j < reads.size(); ++j)
          if (agree(get(reads[i], id), get(reads[j], id))) return static_cast<int>(i);
      return -1;
    };
    for (;;) {
      ids.clear();
      for (const auto& m : reads)
        for (const auto& kv : m) ids.insert(kv.first);
      bool settled = true;
      for (const auto& id : ids) settled = settled && decide(id) >= 0;
      if (settled || reads.size() >= 5) break;
      reads.push_back(d_.psds.read());
    }
    if (reads.size() == 2) return reads[0];  // the usual case: both agree
    PsdMap out;
    for (const auto& id : ids) {
      const int pick = decide(id);
      if (pick < 0) {
        faults_.note(records::fault_kind::psd_unstable,
                     id + ": no two of " + std::to_string(reads.size()) + " readings agree; taken as dark");
        out[id] = std::nullopt;
        continue;
      }
      const auto chosen = get(reads[static_cast<std::size_t>(pick)], id);
      out[id] = chosen;
      for (const auto& m : reads) {
        const auto r = get(m, id);
        if (agree(chosen, r)) continue;
        if (chosen && !r) {
          faults_.note(records::fault_kind::psd_dropout, id + " read dark once, lit at (" + fmt(chosen->x_mm) + ", " +
                                                    fmt(chosen->y_mm) + ") mm by two agreeing reads");
        } else if (!chosen) {
          faults_.note(records::fault_kind::psd_spike, id + " read lit once at (" + fmt(r->x_mm) + ", " + fmt(r->y_mm) +
                                                  ") mm, dark by two agreeing reads");
        } else {
          faults_.note(records::fault_kind::psd_spike, id + " read (" + fmt(r->x_mm) + ", " + fmt(r->y_mm) + ") mm once, (" +
                                                  fmt(chosen->x_mm) + ", " + fmt(chosen->y_mm) + ") mm by two agreeing reads");
        }
      }
    }
    return out;
  }

  std::vector<std::optional<Eigen::Vector2d>> chain_readings(const kinematics::Target& target,
                                                             std::map<std::string, records::PsdReading>* lit = nullptr) {
    const auto all = confirmed_read();
    std::vector<std::optional<Eigen::Vector2d>> r;
    for (const auto& id : target.chain) {
      const auto it = all.find(id);
      if (it == all.end() || !it->second) {
        r.emplace_back();
        continue;
      }
      r.emplace_back(Eigen::Vector2d(it->second->x_mm, it->second->y_mm));
      if (lit) (*lit)[id] = *it->second;
    }
    return r;
  }

  // One fine observation: the chain's PSDs read several times. A PSD dark in
  // most reads is dark; otherwise the mean of the reads near the median
  // (a spike is not averaged in). While the largest coordinate is within two
  // sigma of the mean of the tolerance, or while most reads of a PSD do not
  // agree (spikes), more reads decide.
  std::vector<std::optional<Eigen::Vector2d>> observe(const kinematics::Target& target, double tolerance_mm,
                                                      std::map<std::string, records::PsdReading>& lit) {
    const std::size_t chain = target.chain.size();
    std::vector<std::vector<records::PsdReading>> reads(chain);
    const double sigma = o_.noise ? o_.noise->psd_mm : 0.002;
    const double gate = std::max(6.0 * sigma, 0.02);
    int taken = 0;
    std::vector<std::optional<Eigen::Vector2d>> out(chain);
    for (;;) {
      for (int n = 0; n < o_.reads_per_observation; ++n, ++taken) {
        const auto all = d_.psds.read();
        for (std::size_t k = 0; k < chain; ++k) {
          const auto it = all.find(target.chain[k]);
          if (it != all.end() && it->second) reads[k].push_back(*it->second);
        }
      }
      lit.clear();
      double largest = 0.0, noise_of_mean = 0.0;
      bool all_lit = true, consistent = true;
      for (std::size_t k = 0; k < chain; ++k) {
        out[k].reset();
        const auto& r = reads[k];
        if (2 * static_cast<int>(r.size()) < taken) {
          all_lit = false;
          continue;
        }
        auto median = [&](double records::PsdReading::*field) {
          std::vector<double> v;
          for (const auto& x : r) v.push_back(x.*field);
          std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
          return v[v.size() / 2];
        };
        const double mx = median(&records::PsdReading::x_mm), my = median(&records::PsdReading::y_mm);
        records::PsdReading mean{0.0, 0.0, 0.0};
        int kept = 0;
        for (const auto& x : r)
          if (std::abs(x.x_mm - mx) <= gate && std::abs(x.y_mm - my) <= gate) {
            mean.x_mm += x.x_mm, mean.y_mm += x.y_mm, mean.intensity += x.intensity;
            ++kept;
          }
        consistent = consistent && 2 * kept > static_cast<int>(r.size());  // most reads agree
        if (static_cast<int>(r.size()) < taken)
          faults_.note(records::fault_kind::psd_dropout, target.chain[k] + " dark in " + std::to_string(taken - static_cast<int>(r.size())) +
                                                    " of " + std::to_string(taken) + " reads, lit in the others");
        if (kept < static_cast<int>(r.size()))
          faults_.note(records::fault_kind::psd_spike, target.chain[k] + ": " + std::to_string(static_cast<int>(r.size()) - kept) +
                                                  " of " + std::to_string(r.size()) + " reads beyond " + fmt(gate) +
                                                  " mm of the median (" + fmt(mx) + ", " + fmt(my) + ") mm, not averaged in");
        if (kept == 0) {  // the coordinate-wise median is no read's: take the read nearest it
          double nearest = std::numeric_limits<double>::infinity();
          for (const auto& x : r) {
            const double d = std::max(std::abs(x.x_mm - mx), std::abs(x.y_mm - my));
            if (d < nearest) nearest = d, mean = x;
          }
          kept = 1;
        }
        mean.x_mm /= kept, mean.y_mm /= kept, mean.intensity /= kept;
        mean.reads = kept;  // the solver weights this mean by sqrt(kept)
        out[k] = Eigen::Vector2d(mean.x_mm, mean.y_mm);
        lit[target.chain[k]] = mean;
        largest = std::max({largest, std::abs(mean.x_mm), std::abs(mean.y_mm)});
        noise_of_mean = std::max(noise_of_mean, sigma / std::sqrt(static_cast<double>(kept)));
      }
      const bool undecided = !consistent || (all_lit && std::abs(largest - tolerance_mm) < 2.0 * noise_of_mean);
      if (!undecided || taken + o_.reads_per_observation > o_.max_reads_per_observation) return out;
    }
  }

  PoseOutcome fail(PoseOutcome outcome, PoseResult result, std::string message, int moves0, double seconds0) {
    outcome.result = result;
    if (!outcome.final_error_mm) outcome.final_error_mm = last_residual_mm_;
    outcome.message = std::string(to_string(result)) + ": " + message;
    outcome.moves = guard_.moves() - moves0;
    outcome.seconds = guard_.seconds() - seconds0;
    return outcome;
  }

  // fail() for the pose in progress.
  PoseOutcome fail(const PoseRun& p, PoseResult result, std::string message) {
    return fail(p.outcome, result, std::move(message), p.moves0, p.seconds0);
  }

  // Transfer: re-plans under the current estimate, seeded by the planned joints, moves there and turns the laser on;
  // the failed outcome when it cannot.
  std::optional<PoseOutcome> transfer(PoseRun& p) {
    PoseCheck refused = PoseCheck::ok;
    const auto pose =
        plan_single_pose(servo_model(), servo_T_base_fixture(), p.planned, p.planned.joints, o_.plan, &refused);
    if (!pose)
      return fail(p, PoseResult::ik_failure,
                  "no IK solution inside the joint limits and clear of the fixture for " + p.where +
                      " (nearest solution: " + to_string(refused) + ")");
    report(p.index, p.target.id, "transfer", 0, std::nullopt);
    if (!guard_.move(pose->joints, MoveKind::transfer))
      return fail(p, PoseResult::guard_refused, guard_.last_refusal());
    d_.laser.set_on(true);
    return std::nullopt;
  }

  // Coarse options: the controller's coarse stage on the camera's estimate (coarse_alignment.hpp).
  FineAlignmentOptions coarse_options() const {
    return coarse_controller_options(o_.fine, o_.coarse, o_.guard.max_servo_step_rad);
  }

  // Spot search: a laser spot in a frame pair, grabbed again up to max_spot_retries times; `off` gets the last
  // laser-off frame.
  std::optional<vision::LaserSpotDetection> find_spot(cv::Mat& off) {
    std::optional<vision::LaserSpotDetection> spot;
    for (int attempt = 0; attempt <= o_.max_spot_retries && !spot; ++attempt) {
      const cv::Mat on = grab(true);
      off = grab(false);
      d_.laser.set_on(true);
      spot = vision::find_laser_spot(on, off, o_.spot);
      if (!spot && attempt < o_.max_spot_retries)
        faults_.note(records::fault_kind::spot_not_found,
                     "no single laser spot in a frame pair (none, or a rival); grabbed again");
    }
    return spot;
  }

  // Spot reading: where the spot's ray meets psd0 (mm), the fixture seen in the laser-off frame when it shows the
  // tags (kept to relocalise), else the estimate.
  std::optional<Eigen::Vector2d> spot_reading(const cv::Mat& off, const vision::LaserSpotDetection& spot,
                                              const kinematics::Psd& psd0) {
    std::string why;
    Eigen::Isometry3d T_camera_fixture =
        camera_pose_base(model_, guard_.current()).inverse() * estimate_.T_base_fixture;
    if (auto view = checked_view(off, &why)) {
      T_camera_fixture = view->T_camera_fixture;
      if (o_.relocalise_each_pose) relocalised_ = std::move(view);
    }
    const Eigen::Vector3d u_fixture =
        estimate_.T_base_fixture.linear().transpose() * laser_ray_base(model_, guard_.current()).direction;
    return spot_reading_on_psd(model_.camera, T_camera_fixture, psd0, spot.pixel_px, u_fixture,
                               o_.coarse.housing_margin_mm);
  }

  // Coarse: the camera steers the spot onto the first PSD when it is dark; the failed outcome when it stays dark.
  std::optional<PoseOutcome> coarse_align(PoseRun& p) {
    const kinematics::Target first{p.target.id, {p.target.chain.front()}};
    const auto& psd0 = model_.fixture.psds[static_cast<std::size_t>(model_.fixture.psd_index(p.target.chain.front()))];
    if (chain_readings(first)[0]) return std::nullopt;
    auto coarse_model = std::make_shared<ChainModel>(servo_model(), first, servo_T_base_fixture(), guard_.current());
    FineAlignment coarse(coarse_model, guard_.limits(), coarse_options());
    bool lit = false;
    for (int k = 0; k <= o_.coarse.max_iterations && !lit; ++k) {
      cv::Mat off;
      const auto spot = find_spot(off);
      if (!spot) return fail(p, PoseResult::spot_not_found, "no laser spot in the image for " + p.where);
      const auto reading = spot_reading(off, *spot, psd0);
      if (!reading) return fail(p, PoseResult::spot_not_found, "the spot's ray misses the fixture for " + p.where);
      if (k == o_.coarse.max_iterations) break;
      last_residual_mm_ = reading->cwiseAbs().maxCoeff();
      const auto status = coarse.update(guard_.current(), {*reading});
      report(p.index, p.target.id, "coarse", coarse.iterations(), reading->norm());
      if (status != FineStatus::stepping)
        return fail(p, status == FineStatus::joint_limit ? PoseResult::joint_limit : PoseResult::psd_not_lit,
                    std::string("coarse alignment stopped (") + to_string(status) + ") with the spot " +
                        fmt(reading->norm()) + " mm from " + psd0.id + " for " + p.where);
      if (!guard_.move(coarse.next_joints(), MoveKind::servo))
        return fail(p, PoseResult::guard_refused, guard_.last_refusal());
      ++p.outcome.coarse_steps;
      lit = chain_readings(first)[0].has_value();
    }
    if (!lit)
      return fail(p, PoseResult::psd_not_lit,
                  psd0.id + " still dark after " + std::to_string(p.outcome.coarse_steps) + " coarse steps for " +
                      p.where);
    return std::nullopt;
  }

  // Fine options: the session's, strictly inside the guard's step limit and with the known noise.
  FineAlignmentOptions fine_options() const {
    FineAlignmentOptions fo = o_.fine;
    // Strictly inside the guard's limit: q + step - q may round above the step.
    fo.max_joint_step_rad = std::min(fo.max_joint_step_rad, o_.guard.max_servo_step_rad * (1 - 1e-9));
    if (o_.noise) {
      fo.joint_noise_rad = o_.noise->joint_rad;
      fo.reading_noise_mm = o_.noise->psd_mm / std::sqrt(static_cast<double>(o_.reads_per_observation));
    }
    return fo;
  }

  // Fine: PSD feedback to the tolerance, re-acquiring a lost PSD from the last good joints; the failed outcome when
  // it does not converge. `lit` gets the chain's readings of the last observation.
  std::optional<PoseOutcome> fine_align(PoseRun& p, FineAlignment& fine, double tolerance_mm,
                                        std::map<std::string, records::PsdReading>& lit) {
    for (;;) {
      const auto readings = observe(p.target, tolerance_mm, lit);
      const FineStatus status = fine.update(guard_.current(), readings);
      if (fine.error().size()) last_residual_mm_ = fine.error().cwiseAbs().maxCoeff();
      report(p.index, p.target.id, "fine", fine.iterations(),
             fine.error().size() ? std::optional(fine.error_norm()) : std::nullopt);
      if (status == FineStatus::converged) return std::nullopt;
      if (status == FineStatus::settling) continue;
      if (status == FineStatus::stepping) {
        if (!guard_.move(fine.next_joints(), MoveKind::servo))
          return fail(p, PoseResult::guard_refused, guard_.last_refusal());
        continue;
      }
      p.outcome.fine_steps = fine.iterations();
      p.outcome.error_mm = fine.error_history();
      p.outcome.final_error_mm = last_residual_mm_;
      if (status == FineStatus::lost) {
        if (p.outcome.reacquisitions < o_.max_reacquisitions && fine.last_good_joints() &&
            guard_.move(*fine.last_good_joints(), MoveKind::servo)) {
          ++p.outcome.reacquisitions;
          fine.restart(0.5);
          continue;
        }
        return fail(p, PoseResult::psd_lost,
                    fine.message() + " after " + std::to_string(p.outcome.reacquisitions) + " re-acquisitions for " +
                        p.where);
      }
      const PoseResult result = status == FineStatus::diverged          ? PoseResult::diverged
                                : status == FineStatus::iteration_limit ? PoseResult::not_converged
                                : status == FineStatus::joint_limit     ? PoseResult::joint_limit
                                                                        : PoseResult::model_failed;
      return fail(p, result, fine.message() + " for " + p.where);
    }
  }

  // Record: the aligned pose's record (joints, readings, alignment log, image) to the sink, its beam to the
  // refinement; the outcome.
  PoseOutcome record_pose(PoseRun& p, const FineAlignment& fine, const std::map<std::string, records::PsdReading>& lit,
                          std::size_t fault_mark) {
    p.outcome.fine_steps = fine.iterations();
    p.outcome.error_mm = fine.error_history();
    p.outcome.final_error_mm = fine.error().cwiseAbs().maxCoeff();

    records::Record record;
    record.id = next_record_id_++;
    record.target = p.target.id;
    record.joints = guard_.read_joints();
    record.psd = lit;
    records::AlignmentLog log;
    log.moves = guard_.moves() - p.moves0;
    log.seconds = guard_.seconds() - p.seconds0;
    log.error_mm = fine.error_history();
    log.pose_index = p.index;
    if (sink_.wants_images()) record.images.push_back(sink_.save_record_image(grab(true), record.id));
    log.faults = faults_.since(fault_mark);
    record.alignment = log;
    d_.laser.set_on(true);
    sink_.append(record);
    p.outcome.record_id = record.id;
    if (o_.refine_from_aligned) {
      AlignedBeam beam{p.planned.target_index, record.joints, {}};
      for (const auto& id : p.target.chain) beam.readings_mm.emplace_back(lit.at(id).x_mm, lit.at(id).y_mm);
      beams_.push_back(std::move(beam));
      refined_ = refine_cell(model_, estimate_.T_base_fixture, beams_, o_.refinement);
    }
    p.outcome.moves = log.moves;
    p.outcome.seconds = log.seconds;
    return std::move(p.outcome);
  }

  PoseOutcome align(int index, int count, const PlannedPose& planned, std::size_t fault_mark) {
    (void)count;
    const auto& target = model_.fixture.targets[static_cast<std::size_t>(planned.target_index)];
    PoseOutcome outcome;
    outcome.pose_index = index;
    outcome.target = target.id;
    last_residual_mm_.reset();
    const int moves0 = guard_.moves();
    const double seconds0 = guard_.seconds();
    PoseRun p{index, planned, target, moves0, seconds0, pose_description(target, planned), std::move(outcome)};

    if (auto failed = transfer(p)) return *failed;
    if (auto failed = coarse_align(p)) return *failed;
    if (relocalised_) {
      views_.push_back(std::move(*relocalised_));
      relocalised_.reset();
      estimate_ = fuse_fixture_views(views_);
    }

    auto chain_model = std::make_shared<ChainModel>(servo_model(), target, servo_T_base_fixture(), guard_.current());
    const FineAlignmentOptions fo = fine_options();
    FineAlignment fine(chain_model, guard_.limits(), fo);
    std::map<std::string, records::PsdReading> lit;
    if (auto failed = fine_align(p, fine, fo.tolerance_mm, lit)) return *failed;
    return record_pose(p, fine, lit, fault_mark);
  }

  const CellModel& model_;
  const SessionOptions& o_;
  Devices d_;
  FaultLog faults_;  // before guard_, which notes into it
  ArmGuard guard_;
  RecordSink& sink_;
  const ProgressCallback& progress_;
  vision::TagDetector detector_;
  std::vector<FixtureView> views_;
  std::optional<FixtureView> relocalised_;
  FusedFixture estimate_;
  SessionSummary summary_;
  std::optional<int> first_sighting_moves_;
  std::optional<double> last_residual_mm_;  // of the pose in progress
  std::vector<AlignedBeam> beams_;
  std::optional<RefinedCell> refined_;
  int next_record_id_ = 0;
  std::vector<PoseListener*> listeners_;
};

}  // namespace

Session::Session(CellModel model, SessionOptions options) : model_(std::move(model)), options_(std::move(options)) {
  model_.validate();
  // Colour frames: the spot is searched in the chroma of the laser's own colour.
  if (model_.laser.wavelength_nm) options_.spot.laser_wavelength_nm = *model_.laser.wavelength_nm;
  if (options_.view_joints.empty() && !options_.initial_T_base_fixture)
    throw std::invalid_argument("session: no view_joints and no initial fixture estimate");
  for (std::size_t i = 0; i < options_.view_joints.size(); ++i)
    if (options_.view_joints[i].size() != model_.robot.joint_count() || !options_.view_joints[i].allFinite())
      throw std::invalid_argument("session: view_joints[" + std::to_string(i) + "] must have " +
                                  std::to_string(model_.robot.joint_count()) + " finite values");
  if (options_.max_reacquisitions < 0) throw std::invalid_argument("session: max_reacquisitions must not be negative");
  if (options_.reads_per_observation < 1 || options_.max_reads_per_observation < options_.reads_per_observation)
    throw std::invalid_argument("session: need 1 <= reads_per_observation <= max_reads_per_observation");
  if (options_.noise && !(options_.noise->joint_rad >= 0 && options_.noise->psd_mm >= 0 &&
                          std::isfinite(options_.noise->joint_rad) && std::isfinite(options_.noise->psd_mm)))
    throw std::invalid_argument("session: noise.joint_rad and noise.psd_mm must be finite and not negative");
}

SessionSummary Session::run(Devices devices, RecordSink& sink, const ProgressCallback& progress) {
  Run run(model_, options_, devices, sink, progress);
  return run.run();
}

std::string no_pose_planned(const SessionSummary& summary) {
  std::string why;
  for (const auto& m : summary.plan_messages) why += (why.empty() ? "" : "; ") + m;
  return "no pose could be planned (" + (why.empty() ? std::string("no target asked for poses") : why) +
         "): the arm cannot put the beam on a target within the session's distance, roll and cone ranges with the "
         "camera seeing the PSD and clear of the fixture";
}

}  // namespace pointcal::servo
