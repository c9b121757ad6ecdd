#include "pointcal/sim/scenario.hpp"

#include <cmath>
#include <random>
#include <stdexcept>

#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/session_plan.hpp"

namespace pointcal::sim {
namespace {

double non_negative(const datasets::YamlNode& node) {
  const double v = node.as_double();
  if (v < 0) node.fail("a number >= 0");
  return v;
}

template <typename F> void optional_key(const datasets::YamlNode& map, const std::string& key, F&& read) {
  if (auto child = map.optional(key)) read(*child);
}

void read_image_options(const datasets::YamlNode& n, RenderOptions& r) {
  optional_key(n, "noise_grey", [&](const auto& v) { r.noise_grey = non_negative(v); });
  optional_key(n, "blur_sigma_px", [&](const auto& v) { r.blur_sigma_px = non_negative(v); });
  optional_key(n, "lighting_gradient", [&](const auto& v) { r.lighting_gradient = v.as_vector2(); });
  optional_key(n, "exposure_grey", [&](const auto& v) { r.exposure_grey = non_negative(v); });
  optional_key(n, "background_grey", [&](const auto& v) { r.background_grey = non_negative(v); });
  optional_key(n, "ambient_fraction", [&](const auto& v) { r.ambient_fraction = non_negative(v); });
  optional_key(n, "spot_sigma_mm", [&](const auto& v) {
    r.spot_sigma_mm = v.as_double();
    if (!(r.spot_sigma_mm > 0)) v.fail("a number > 0");
  });
  optional_key(n, "spot_peak_grey", [&](const auto& v) { r.spot_peak_grey = non_negative(v); });
  optional_key(n, "supersampling", [&](const auto& v) {
    r.supersampling = v.as_int();
    if (r.supersampling < 1 || r.supersampling > 64) v.fail("an integer in 1..64");
  });
  optional_key(n, "plate_margin_mm", [&](const auto& v) { r.plate_margin_mm = non_negative(v); });
  optional_key(n, "plate_bounds_mm", [&](const auto& v) {
    const Eigen::VectorXd b = v.as_doubles(4);
    if (!(b[0] < b[1]) || !(b[2] < b[3])) v.fail("[x_min, x_max, y_min, y_max] with min < max");
    r.plate_bounds_mm = Eigen::Vector4d(b[0], b[1], b[2], b[3]);
  });
  optional_key(n, "colour", [&](const auto& v) {
    if (v.as_bool() && !r.colour) r.colour = ColourOptions{};
  });
  optional_key(n, "plate_rgb", [&](const auto& v) {
    const Eigen::Vector3d rgb = v.as_vector3();
    if (!(rgb.minCoeff() >= 0 && rgb.maxCoeff() <= 1)) v.fail("[r, g, b] factors of plate_albedo, each in [0, 1]");
    if (!r.colour) r.colour = ColourOptions{};
    r.colour->plate_rgb = rgb;
  });
  optional_key(n, "lamps", [&](const auto& list) {
    for (const auto& l : list.elements()) {
      ImageLamp lamp;
      lamp.centre_px = l["centre_px"].as_vector2();
      lamp.radius_px = l["radius_px"].as_double();
      if (!(lamp.radius_px > 0)) l["radius_px"].fail("a radius > 0");
      if (auto g = l.optional("grey")) lamp.grey = non_negative(*g);
      if (auto g = l.optional("glow_grey")) lamp.glow_grey = non_negative(*g);
      r.lamps.push_back(lamp);
    }
  });
  optional_key(n, "glints", [&](const auto& list) {
    for (const auto& g : list.elements()) {
      ImageGlint glint;
      glint.centre_px = g["centre_px"].as_vector2();
      glint.sigma_px = g["sigma_px"].as_double();
      if (!(glint.sigma_px > 0)) g["sigma_px"].fail("a sigma > 0");
      if (auto p = g.optional("peak_grey")) glint.peak_grey = non_negative(*p);
      r.glints.push_back(glint);
    }
  });
  optional_key(n, "occluders", [&](const auto& list) {
    for (const auto& o : list.elements()) {
      ImageOccluder occ;
      occ.centre_px = o["centre_px"].as_vector2();
      occ.radius_px = non_negative(o["radius_px"]);
      if (auto g = o.optional("grey")) occ.grey = non_negative(*g);
      r.occluders.push_back(occ);
    }
  });
}

}  // namespace

Scenario read_scenario(const datasets::YamlNode& root) {
  Scenario s;
  s.file = root.file();
  if (root["format"].as_string() != "pointcal-scenario") root["format"].fail("'pointcal-scenario'");
  if (root["version"].as_int() != 1) root["version"].fail("version 1");
  s.robot = datasets::read_robot(root["robot"]);
  s.laser = datasets::read_laser(root["laser"]);
  s.camera = datasets::read_camera(root["camera"]);  // the simulator always renders images
  s.fixture = datasets::read_fixture(root["fixture"]);
  if (auto noise = root.optional("noise")) s.noise = datasets::read_noise(*noise);
  const int n = s.robot.joint_count();

  const datasets::YamlNode truth = root["truth"];
  s.truth.joint_offsets_rad = truth["joint_offsets"].as_doubles(static_cast<std::size_t>(n));
  s.truth.T_base_fixture = datasets::read_transform(truth["T_base_fixture"]);
  if (auto laser = truth.optional("laser")) s.truth.laser = datasets::read_laser(*laser);
  if (auto robot = truth.optional("robot")) {
    s.truth.robot = datasets::read_robot(*robot);
    if (s.truth.robot->joint_count() != n)
      robot->fail("a robot of the nominal's " + std::to_string(n) + " joints, got " +
                  std::to_string(s.truth.robot->joint_count()));
  }
  if (auto he = truth.optional("T_flange_camera")) s.truth.T_flange_camera = datasets::read_transform(*he);
  if (auto psds = truth.optional("psds")) {
    for (const auto& p : psds->elements()) {
      PsdTruth t;
      t.id = p["id"].as_string();
      if (s.fixture.psd_index(t.id) < 0) p["id"].fail("expected the id of a PSD on the fixture drawing, got '" + t.id + "'");
      t.T_fixture_psd = datasets::read_transform(p["T_fixture_psd"]);
      s.truth.psds.push_back(t);
    }
  }

  s.session = datasets::read_session_plan(root["session"], s.robot, s.fixture, /*poses_required=*/true);

  {
    const datasets::YamlNode seed = root["seed"];
    const int value = seed.as_int();
    if (value < 0) seed.fail("a seed >= 0");
    s.seed = static_cast<std::uint64_t>(value);
  }

  s.world.joint_repeatability_rad = s.noise.joint_rad;
  s.world.psd_noise_mm = s.noise.psd_mm;
  if (auto sim = root.optional("sim")) {
    WorldOptions& w = s.world;
    optional_key(*sim, "joint_speed_rad_s", [&](const auto& v) {
      w.joint_speed_rad_s = v.as_double();
      if (!(w.joint_speed_rad_s > 0)) v.fail("a speed > 0");
    });
    optional_key(*sim, "settle_s", [&](const auto& v) { w.settle_s = non_negative(v); });
    optional_key(*sim, "joint_resolution_rad", [&](const auto& v) { w.joint_resolution_rad = non_negative(v); });
    optional_key(*sim, "psd_resolution_mm", [&](const auto& v) { w.psd_resolution_mm = non_negative(v); });
    optional_key(*sim, "psd_intensity_noise", [&](const auto& v) { w.psd_intensity_noise = non_negative(v); });
    optional_key(*sim, "psd_housing_margin_mm", [&](const auto& v) {
      w.optics.psd_housing_margin_mm = non_negative(v);
      w.render.psd_housing_margin_mm = w.optics.psd_housing_margin_mm;
    });
    optional_key(*sim, "max_bounces", [&](const auto& v) {
      w.optics.max_bounces = v.as_int();
      if (w.optics.max_bounces < 0) v.fail("a count >= 0");
    });
    optional_key(*sim, "psd_centre_error_mm", [&](const auto& v) { s.psd_centre_error_mm = non_negative(v); });
    optional_key(*sim, "psd_tilt_error_rad", [&](const auto& v) { s.psd_tilt_error_rad = non_negative(v); });
    optional_key(*sim, "image", [&](const auto& v) { read_image_options(v, w.render); });
    optional_key(*sim, "per_pose_streams", [&](const auto& v) { w.per_pose_streams = v.as_bool(); });
  }
  if (s.world.render.colour) {
    // The spot's colour is the real laser's (truth.laser, else the nominal one).
    const auto& laser = s.truth.laser.value_or(s.laser);
    s.world.render.colour->laser_rgb = laser_sensor_rgb(laser.wavelength_nm.value_or(kinematics::kDefaultLaserWavelengthNm));
  }
  if (auto faults = root.optional("faults")) {
    FaultRates& f = s.world.faults;
    auto probability = [](const datasets::YamlNode& v) {
      const double p = v.as_double();
      if (!(p >= 0.0 && p <= 1.0)) v.fail("a probability in [0, 1]");
      return p;
    };
    optional_key(*faults, "psd_dropout", [&](const auto& v) { f.psd_dropout = probability(v); });
    optional_key(*faults, "psd_spike", [&](const auto& v) { f.psd_spike = probability(v); });
    optional_key(*faults, "psd_spike_mm", [&](const auto& v) { f.psd_spike_mm = non_negative(v); });
    optional_key(*faults, "tag_occluded", [&](const auto& v) { f.tag_occluded = probability(v); });
    optional_key(*faults, "false_tag", [&](const auto& v) { f.false_tag = probability(v); });
    optional_key(*faults, "second_spot", [&](const auto& v) { f.second_spot = probability(v); });
    optional_key(*faults, "frame_lost", [&](const auto& v) { f.frame_lost = probability(v); });
    optional_key(*faults, "move_refused", [&](const auto& v) { f.move_refused = probability(v); });
    optional_key(*faults, "move_short", [&](const auto& v) { f.move_short = probability(v); });
  }
  return s;
}

Scenario load_scenario(const std::filesystem::path& path) {
  return read_scenario(datasets::YamlNode::load_file(path));
}

kinematics::Fixture manufactured_fixture(const kinematics::Fixture& drawing, const std::vector<PsdTruth>& given,
                                         double max_centre_mm, double max_tilt_rad, std::uint64_t seed) {
  kinematics::Fixture real = drawing;
  std::mt19937_64 rng(seed ^ 0x66697874757265ULL);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (auto& psd : real.psds) {
    // Draw for every PSD, so that giving one PSD's truth leaves the others' draws unchanged.
    const double r = max_centre_mm * unit(rng), phi = 2 * M_PI * unit(rng);
    const double tilt = max_tilt_rad * unit(rng), psi = 2 * M_PI * unit(rng);
    Eigen::Isometry3d error = Eigen::Isometry3d::Identity();
    error.translation() = Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), 0.0);
    error.linear() = Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(psi), std::sin(psi), 0.0)).toRotationMatrix();
    psd.T_fixture_psd = psd.T_fixture_psd * error;
  }
  for (const auto& g : given) {
    const int i = real.psd_index(g.id);
    if (i < 0) throw std::invalid_argument("truth.psds: no PSD '" + g.id + "' on fixture '" + drawing.name + "'");
    real.psds[i].T_fixture_psd = g.T_fixture_psd;
  }
  return real;
}

WorldTruth world_truth(const Scenario& s) {
  WorldTruth t;
  t.robot = s.truth.robot.value_or(s.robot);
  t.joint_offsets_rad = s.truth.joint_offsets_rad;
  t.laser = s.truth.laser.value_or(s.laser);
  t.camera = s.camera;
  if (s.truth.T_flange_camera) t.camera.T_flange_camera = *s.truth.T_flange_camera;
  t.fixture = manufactured_fixture(s.fixture, s.truth.psds, s.psd_centre_error_mm, s.psd_tilt_error_rad, s.seed);
  t.T_base_fixture = s.truth.T_base_fixture;
  return t;
}

std::unique_ptr<World> make_world(const Scenario& s) {
  Eigen::VectorXd start(s.robot.joint_count());
  if (!s.session.view_joints.empty()) {
    start = s.session.view_joints.front();
  } else {
    for (int i = 0; i < start.size(); ++i) start[i] = 0.5 * (s.robot.joints[i].min_rad + s.robot.joints[i].max_rad);
  }
  return std::make_unique<World>(world_truth(s), s.camera, s.world, s.seed, start);
}

}  // namespace pointcal::sim
