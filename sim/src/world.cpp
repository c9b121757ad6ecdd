#include "pointcal/sim/world.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/vision/camera_geometry.hpp"

namespace pointcal::sim {
namespace {

// SplitMix64: independent, reproducible streams from one seed.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

double quantise(double value, double quantum) { return quantum > 0 ? std::round(value / quantum) * quantum : value; }

void check_joints(const kinematics::RobotModel& robot, const Eigen::VectorXd& q, const std::string& what) {
  if (q.size() != robot.joint_count()) {
    throw std::invalid_argument(what + ": " + std::to_string(q.size()) + " joint values for a " +
                                std::to_string(robot.joint_count()) + "-joint arm");
  }
  for (int i = 0; i < q.size(); ++i) {
    const auto& j = robot.joints[i];
    std::ostringstream msg;
    if (!std::isfinite(q[i])) {
      msg << what << ": joint " << i + 1 << " target is not finite";
      throw std::invalid_argument(msg.str());
    }
    if (q[i] < j.min_rad || q[i] > j.max_rad) {
      msg << what << ": joint " << i + 1 << " target " << q[i] << " rad is outside its limits [" << j.min_rad
          << ", " << j.max_rad << "]";
      throw std::invalid_argument(msg.str());
    }
  }
}

}  // namespace

World::World(WorldTruth truth, vision::CameraModel nominal_camera, WorldOptions options, std::uint64_t seed,
             const Eigen::VectorXd& start_q)
    : truth_(std::move(truth)),
      nominal_camera_(std::move(nominal_camera)),
      options_(std::move(options)),
      seed_(seed),
      renderer_(truth_.camera),
      joint_rng_(mix(seed ^ 0x6a6f696e74ULL)),
      psd_rng_(mix(seed ^ 0x707364ULL)),
      fault_rng_(mix(seed ^ 0x6661756c74ULL)) {
  truth_.robot.validate();
  if (truth_.joint_offsets_rad.size() != truth_.robot.joint_count() || !truth_.joint_offsets_rad.allFinite())
    throw std::invalid_argument("world: truth.joint_offsets needs " + std::to_string(truth_.robot.joint_count()) +
                                " finite values");
  if (std::abs(truth_.laser.direction_flange.norm() - 1.0) > 1e-6 || !truth_.laser.origin_flange_mm.allFinite())
    throw std::invalid_argument("world: the true laser needs a finite origin and a unit direction");
  if (!truth_.T_base_fixture.matrix().allFinite()) throw std::invalid_argument("world: non-finite T_base_fixture");
  for (double v : {options_.joint_repeatability_rad, options_.joint_resolution_rad, options_.psd_noise_mm,
                   options_.psd_resolution_mm, options_.psd_intensity_noise, options_.settle_s})
    if (!std::isfinite(v) || v < 0) throw std::invalid_argument("world: noise, resolution and settle time must be >= 0");
  if (!(options_.joint_speed_rad_s > 0)) throw std::invalid_argument("world: joint speed must be > 0");
  const FaultRates& f = options_.faults;
  for (double p : {f.psd_dropout, f.psd_spike, f.tag_occluded, f.false_tag, f.second_spot, f.frame_lost,
                   f.move_refused, f.move_short})
    if (!(p >= 0 && p <= 1)) throw std::invalid_argument("world: fault probabilities must be in [0, 1]");
  if (!std::isfinite(f.psd_spike_mm) || f.psd_spike_mm < 0)
    throw std::invalid_argument("world: psd_spike_mm must be finite and >= 0");
  check_joints(truth_.robot, start_q, "world: start joints");
  plate_bounds_mm_ = plate_bounds(truth_.fixture, options_.render);
  q_reading_ = start_q;
  q_error_ = Eigen::VectorXd::Zero(start_q.size());
}

Eigen::VectorXd World::true_joint_variables() const { return q_reading_ + q_error_ + truth_.joint_offsets_rad; }

Eigen::Isometry3d World::true_T_base_flange() const {
  const Eigen::VectorXd joints = true_joint_variables();
  return kinematics::flange_pose<double>(truth_.robot, std::span<const double>(joints.data(), joints.size()));
}

Eigen::Isometry3d World::true_T_camera_fixture() const {
  return (true_T_base_flange() * truth_.camera.T_flange_camera).inverse() * truth_.T_base_fixture;
}

kinematics::Ray<double> World::true_beam_fixture() const {
  const Eigen::Isometry3d T_fixture_flange = truth_.T_base_fixture.inverse() * true_T_base_flange();
  return {T_fixture_flange * truth_.laser.origin_flange_mm,
          (T_fixture_flange.linear() * truth_.laser.direction_flange).normalized()};
}

std::vector<BeamHit> World::trace() const {
  return trace_beam(true_beam_fixture(), truth_.fixture, plate_bounds_mm_, options_.optics);
}

std::vector<LaserSpot> World::spots() const {
  std::vector<LaserSpot> out;
  if (!laser_on_) return out;
  for (const BeamHit& h : trace()) {
    // The diffuse part seen by the camera: all of it on the plate and housings, the unreflected rest on a PSD.
    double visible = h.power;
    if (h.surface == BeamHit::Surface::psd_active) visible *= 1.0 - truth_.fixture.psds[h.psd_index].reflectance;
    out.push_back({h.point_fixture_mm, visible});
  }
  return out;
}

std::map<std::string, std::optional<records::PsdReading>> World::ideal_psd_readings() const {
  std::map<std::string, std::optional<records::PsdReading>> out;
  for (const auto& psd : truth_.fixture.psds) out[psd.id] = std::nullopt;
  if (!laser_on_) return out;
  // A lateral-effect PSD reports the centroid of all the light on it.
  std::map<int, Eigen::Vector3d> sums;  // sum w x, sum w y, sum w
  for (const BeamHit& h : trace()) {
    if (h.surface != BeamHit::Surface::psd_active) continue;
    const double w = h.power * h.cos_incidence;
    auto [it, fresh] = sums.try_emplace(h.psd_index, Eigen::Vector3d::Zero());
    it->second += Eigen::Vector3d(w * h.x_mm, w * h.y_mm, w);
  }
  for (const auto& [index, s] : sums) {
    if (!(s.z() > 0)) continue;
    out[truth_.fixture.psds[index].id] = records::PsdReading{s.x() / s.z(), s.y() / s.z(), s.z()};
  }
  return out;
}

cv::Mat World::render_frame(std::uint64_t frame_seed) const {
  return renderer_.render(true_T_camera_fixture(), truth_.fixture, spots(), options_.render, frame_seed);
}

int World::Arm::joint_count() const { return w->truth_.robot.joint_count(); }

std::vector<std::pair<double, double>> World::Arm::joint_limits() const {
  std::vector<std::pair<double, double>> limits;
  for (const auto& j : w->truth_.robot.joints) limits.emplace_back(j.min_rad, j.max_rad);
  return limits;
}

Eigen::VectorXd World::Arm::read_joints() { return w->q_reading_; }

void World::start_pose(int pose_index) {
  if (!options_.per_pose_streams) return;
  const std::uint64_t pose = mix(static_cast<std::uint64_t>(pose_index) + 1);
  joint_rng_.seed(mix(seed_ ^ pose ^ 0x6a6f696e74ULL));
  psd_rng_.seed(mix(seed_ ^ pose ^ 0x707364ULL));
  fault_rng_.seed(mix(seed_ ^ pose ^ 0x6661756c74ULL));
  frames_ = (static_cast<std::uint64_t>(pose_index) + 1) << 32;
}

bool World::draw_fault(double probability, const char* kind) {
  if (!(probability > 0)) return false;  // no draw: a fault-free world keeps its streams
  if (std::uniform_real_distribution<double>(0.0, 1.0)(fault_rng_) >= probability) return false;
  ++injected_[kind];
  return true;
}

Eigen::VectorXd World::Arm::move_to(const Eigen::VectorXd& q_target) {
  check_joints(w->truth_.robot, q_target, "robot move_to");
  const WorldOptions& o = w->options_;
  if (w->draw_fault(o.faults.move_refused, "move_refused"))
    throw servo::DeviceRefusal("simulated controller: move refused (injected fault)");
  Eigen::VectorXd q_goal = q_target;
  // A move that goes nowhere cannot stop short.
  if ((q_target - w->q_reading_).cwiseAbs().maxCoeff() > 0 && w->draw_fault(o.faults.move_short, "move_short")) {
    const double fraction = std::uniform_real_distribution<double>(0.2, 0.8)(w->fault_rng_);
    q_goal = w->q_reading_ + fraction * (q_target - w->q_reading_);
  }
  const double travel_rad = (q_goal - w->q_reading_).cwiseAbs().maxCoeff();
  w->count_.moves += 1;
  w->count_.seconds += travel_rad / o.joint_speed_rad_s + o.settle_s;
  std::normal_distribution<double> repeat(0.0, 1.0);
  for (int i = 0; i < q_goal.size(); ++i) {
    w->q_reading_[i] = quantise(q_goal[i], o.joint_resolution_rad);
    w->q_error_[i] = o.joint_repeatability_rad * repeat(w->joint_rng_);
  }
  return w->q_reading_;
}

std::map<std::string, std::optional<records::PsdReading>> World::Psds::read() {
  auto readings = w->ideal_psd_readings();
  const WorldOptions& o = w->options_;
  std::normal_distribution<double> unit(0.0, 1.0);
  for (auto& [id, reading] : readings) {
    if (!reading) continue;
    reading->x_mm = quantise(reading->x_mm + o.psd_noise_mm * unit(w->psd_rng_), o.psd_resolution_mm);
    reading->y_mm = quantise(reading->y_mm + o.psd_noise_mm * unit(w->psd_rng_), o.psd_resolution_mm);
    reading->intensity = std::max(0.0, reading->intensity * (1.0 + o.psd_intensity_noise * unit(w->psd_rng_)));
  }
  for (auto& [id, reading] : readings) {
    if (!reading) continue;
    if (w->draw_fault(o.faults.psd_dropout, "psd_dropout")) {
      reading.reset();
    } else if (w->draw_fault(o.faults.psd_spike, "psd_spike")) {
      const double angle = std::uniform_real_distribution<double>(0.0, 2.0 * M_PI)(w->fault_rng_);
      reading->x_mm += o.faults.psd_spike_mm * std::cos(angle);
      reading->y_mm += o.faults.psd_spike_mm * std::sin(angle);
    }
  }
  return readings;
}

cv::Mat World::Cam::grab() { return w->grab_frame(); }

cv::Mat World::grab_frame() {
  const std::uint64_t frame_seed = mix(seed_ ^ mix(++frames_));
  const FaultRates& f = options_.faults;
  if (!f.any()) return render_frame(frame_seed);
  if (draw_fault(f.frame_lost, "frame_lost")) throw servo::DeviceRefusal("simulated camera: frame lost (injected fault)");
  // Faults of the scene: drawn on a copy of what the camera sees.
  kinematics::Fixture scene = truth_.fixture;
  RenderOptions render = options_.render;
  render.plate_bounds_mm = plate_bounds_mm_;  // a false tag must not grow the plate
  std::vector<LaserSpot> lit = spots();
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Eigen::Vector4d& b = plate_bounds_mm_;
  const Eigen::Isometry3d T_camera_fixture = true_T_camera_fixture();
  if (!scene.tags.empty() && draw_fault(f.tag_occluded, "tag_occluded")) {
    const auto& tag = scene.tags[static_cast<std::size_t>(unit(fault_rng_) * scene.tags.size()) % scene.tags.size()];
    const Eigen::Vector3d c = tag.T_fixture_tag.translation();
    const auto centre = vision::project_fixture_point(truth_.camera, T_camera_fixture, c);
    const auto edge = vision::project_fixture_point(truth_.camera, T_camera_fixture,
                                                    tag.T_fixture_tag * Eigen::Vector3d(0.8 * tag.size_mm, 0.0, 0.0));
    if (centre && edge) render.occluders.push_back({*centre, (*edge - *centre).norm() + 2.0, 30.0});
  }
  if (!scene.tags.empty() && draw_fault(f.false_tag, "false_tag")) {
    kinematics::FixtureTag fake =
        scene.tags[static_cast<std::size_t>(unit(fault_rng_) * scene.tags.size()) % scene.tags.size()];
    const double x = b[0] + unit(fault_rng_) * (b[1] - b[0]), y = b[2] + unit(fault_rng_) * (b[3] - b[2]);
    const double yaw = unit(fault_rng_) * 2.0 * M_PI;
    fake.T_fixture_tag = Eigen::Translation3d(x, y, 0.0) * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());
    scene.tags.push_back(fake);
  }
  if (laser_on_ && draw_fault(f.second_spot, "second_spot")) {
    // A reflection on a PSD's grey housing, beside the window (on the white plate a spot saturates and is faint).
    if (!scene.psds.empty()) {
      const auto& psd = scene.psds[static_cast<std::size_t>(unit(fault_rng_) * scene.psds.size()) % scene.psds.size()];
      const double side = unit(fault_rng_) < 0.5 ? -1.0 : 1.0;
      const Eigen::Vector3d p_psd(side * (0.5 * psd.active_size_mm.x() + 0.5 * options_.render.psd_housing_margin_mm),
                                  (unit(fault_rng_) - 0.5) * psd.active_size_mm.y(), 0.0);
      lit.push_back({psd.T_fixture_psd * p_psd, 0.8 + 0.4 * unit(fault_rng_)});
    } else {
      const double x = b[0] + unit(fault_rng_) * (b[1] - b[0]), y = b[2] + unit(fault_rng_) * (b[3] - b[2]);
      lit.push_back({Eigen::Vector3d(x, y, 0.0), 0.8 + 0.4 * unit(fault_rng_)});
    }
  }
  return renderer_.render(T_camera_fixture, scene, lit, render, frame_seed);
}

}  // namespace pointcal::sim
