// Vision per frame on one core: tag detection (libapriltag, nthreads = 1) +
// fixture pose + laser spot on 1280 x 1024 frames rendered by the simulator,
// and OpenCV's cv::aruco with DICT_APRILTAG_36h11 on the same frames.
// BM_DetectPoseSpot/D/M: quad_decimate D / 10; M = 1 the default detector
// (anti-aliased decimation, corners refined on the full image), M = 0
// libapriltag alone (no anti-aliasing, libapriltag's corners): /15/0 is the
// configuration measured before the speed work, the baseline for the ratios.
// Counters give the accuracy against the renderer's ground truth (corner RMS
// px, pose mm / deg, spot px).
// Colour (docs/COLOUR.md): the same four views rendered as colour frames (a
// mid-grey anodised plate, a red spot over-exposed to a white core, two lamps
// and three glints); BM_*Colour against the grey BM_* of the same run:
// BM_DetectPoseSpotColour/20/1 vs BM_DetectPoseSpot/20/1 (the whole frame),
// BM_SpotPairColour vs BM_SpotPair, BM_SpotSingleColour vs BM_SpotSingleGrey.
#include <algorithm>
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/aruco.hpp>

#include "pointcal/datasets/section_files.hpp"
#include "pointcal/sim/camera_renderer.hpp"
#include "pointcal/vision/camera_geometry.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/laser_spot.hpp"
#include "pointcal/vision/tag_detector.hpp"

namespace {

using namespace pointcal;

struct Frame {
  Eigen::Isometry3d T_camera_fixture;
  Eigen::Vector3d spot_fixture_mm;
  cv::Mat on, off;
};

struct Scene {
  vision::CameraModel camera;
  kinematics::Fixture fixture;
  std::vector<Frame> frames;
};

Eigen::Isometry3d looking_down(double distance_mm, double tilt_rad, double yaw_rad) {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  Eigen::Isometry3d T_fixture_camera = Eigen::Isometry3d::Identity();
  T_fixture_camera.linear() = R;
  T_fixture_camera.translation() = Eigen::Vector3d(5.0, -3.0, 0.0) - distance_mm * R.col(2);
  return T_fixture_camera.inverse();
}

const Scene& scene() {
  static const Scene s = [] {
    Scene out;
    out.camera.width_px = 1280;
    out.camera.height_px = 1024;
    out.camera.fx_px = out.camera.fy_px = 1100.0;
    out.camera.cx_px = 639.5;
    out.camera.cy_px = 511.5;
    out.camera.distortion = {-0.12, 0.05, 0.0007, -0.0004, -0.01};
    out.fixture = datasets::load_fixture_file(POINTCAL_SOURCE_DIR "/data/fixtures/dual-psd.yaml");
    const sim::CameraRenderer renderer(out.camera);
    const double tilts[] = {0.25, -0.3, 0.1, 0.35};
    const double yaws[] = {0.4, 2.5, -1.2, 1.4};
    const Eigen::Vector3d spots[] = {{10.3, 30.7, 0}, {-60.2, 12.4, 0}, {55.5, -31.1, 0}, {0.25, -55.6, 0}};
    for (int i = 0; i < 4; ++i) {
      Frame f;
      f.T_camera_fixture = looking_down(300.0, tilts[i], yaws[i]);
      f.spot_fixture_mm = spots[i];
      f.on = renderer.render(f.T_camera_fixture, out.fixture, {{spots[i], 1.0}}, sim::RenderOptions{}, 100 + i);
      f.off = renderer.render(f.T_camera_fixture, out.fixture, {}, sim::RenderOptions{}, 200 + i);
      out.frames.push_back(f);
    }
    return out;
  }();
  return s;
}

/// The same views as colour frames (CV_8UC3, BGR).
const Scene& colour_scene() {
  static const Scene s = [] {
    Scene out = scene();
    const sim::CameraRenderer renderer(out.camera);
    sim::RenderOptions options;
    options.colour = sim::ColourOptions{};
    options.colour->plate_rgb = Eigen::Vector3d(0.5, 0.5, 0.54);
    options.colour->laser_rgb = sim::laser_sensor_rgb(650.0);
    options.spot_peak_grey = 400.0;
    options.lamps = {{{70, 60}, 18, 900, 60}, {{1215, 965}, 10, 700, 60}};
    options.glints = {{{300, 880}, 1.5, 350}, {{1010, 140}, 2.0, 250}, {{640, 990}, 1.2, 400}};
    for (std::size_t i = 0; i < out.frames.size(); ++i) {
      Frame& f = out.frames[i];
      f.on = renderer.render(f.T_camera_fixture, out.fixture, {{f.spot_fixture_mm, 1.0}}, options, 300 + i);
      f.off = renderer.render(f.T_camera_fixture, out.fixture, {}, options, 400 + i);
    }
    return out;
  }();
  return s;
}

std::array<Eigen::Vector3d, 4> tag_corners(const kinematics::Fixture& fixture, int id) {
  for (const auto& t : fixture.tags)
    if (t.id == id) return t.corners_fixture_mm();
  return {};
}

/// Accuracy accumulators over the frames, reported as counters.
struct Accuracy {
  double corner_sq = 0;
  int corners = 0;
  double pose_mm = 0, pose_deg = 0, spot_px = 0;
  int frames = 0;
  void report(benchmark::State& state) const {
    state.counters["corner_rms_px"] = corners ? std::sqrt(corner_sq / corners) : NAN;
    state.counters["corners_found"] = corners;
    if (frames) {
      state.counters["pose_err_mm"] = pose_mm / frames;
      state.counters["pose_err_deg"] = pose_deg / frames;
      state.counters["spot_err_px"] = spot_px / frames;
    }
  }
};

/// Tags, pose and the spot of the on/off pair per frame; `colour` frames or grey.
void detect_pose_spot(benchmark::State& state, const Scene& s) {
  vision::TagDetectorOptions options;
  options.nthreads = 1;
  options.quad_decimate = static_cast<float>(state.range(0)) / 10.0f;
  options.antialias = options.refine_corners = state.range(1) == 1;
  vision::TagDetector detector(s.fixture, options);
  Accuracy accuracy;
  std::size_t i = 0;
  for (auto _ : state) {
    const Frame& f = s.frames[i++ % s.frames.size()];
    const auto tags = detector.detect(f.on);
    const auto pose = vision::estimate_fixture_pose(s.camera, s.fixture, tags);
    const auto spot = vision::find_laser_spot(f.on, f.off);
    benchmark::DoNotOptimize(spot);
    benchmark::DoNotOptimize(pose);
    if (i <= s.frames.size()) {  // accuracy once per frame
      for (const auto& tag : tags) {
        const auto corners = tag_corners(s.fixture, tag.id);
        for (int k = 0; k < 4; ++k, ++accuracy.corners)
          accuracy.corner_sq +=
              (tag.corners_px[k] - *vision::project_fixture_point(s.camera, f.T_camera_fixture, corners[k])).squaredNorm();
      }
      accuracy.pose_mm += (pose.T_camera_fixture.translation() - f.T_camera_fixture.translation()).norm();
      accuracy.pose_deg +=
          Eigen::AngleAxisd(pose.T_camera_fixture.linear().transpose() * f.T_camera_fixture.linear()).angle() * 180 / M_PI;
      const Eigen::Vector2d truth = *vision::project_fixture_point(s.camera, f.T_camera_fixture, f.spot_fixture_mm);
      accuracy.spot_px += spot ? (spot->pixel_px - truth).norm() : NAN;
      ++accuracy.frames;
    }
  }
  accuracy.report(state);
}

void BM_DetectPoseSpot(benchmark::State& state) { detect_pose_spot(state, scene()); }
void BM_DetectPoseSpotColour(benchmark::State& state) { detect_pose_spot(state, colour_scene()); }
BENCHMARK(BM_DetectPoseSpotColour)->Args({20, 1})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DetectPoseSpot)
    ->Args({15, 0})
    ->Args({10, 0})
    ->Args({20, 0})
    ->Args({10, 1})
    ->Args({20, 1})
    ->Args({30, 1})
    ->Unit(benchmark::kMillisecond);

void BM_TagsOnly(benchmark::State& state) {
  const Scene& s = scene();
  vision::TagDetectorOptions options;
  options.quad_decimate = static_cast<float>(state.range(0)) / 10.0f;
  vision::TagDetector detector(s.fixture, options);
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(detector.detect(s.frames[i++ % s.frames.size()].on));
}
BENCHMARK(BM_TagsOnly)->Arg(20)->Unit(benchmark::kMillisecond);

void BM_PoseOnly(benchmark::State& state) {
  const Scene& s = scene();
  vision::TagDetector detector(s.fixture);
  const auto tags = detector.detect(s.frames[0].on);
  for (auto _ : state) benchmark::DoNotOptimize(vision::estimate_fixture_pose(s.camera, s.fixture, tags));
}
BENCHMARK(BM_PoseOnly)->Unit(benchmark::kMicrosecond);

void BM_SpotPair(benchmark::State& state) {
  const Scene& s = scene();
  for (auto _ : state) benchmark::DoNotOptimize(vision::find_laser_spot(s.frames[0].on, s.frames[0].off));
}
BENCHMARK(BM_SpotPair)->Unit(benchmark::kMillisecond);

void BM_SpotPairColour(benchmark::State& state) {
  const Scene& s = colour_scene();  // frame 0, as BM_SpotPair
  for (auto _ : state) benchmark::DoNotOptimize(vision::locate_laser_spot(s.frames[0].on, s.frames[0].off));
}
BENCHMARK(BM_SpotPairColour)->Unit(benchmark::kMillisecond);

/// One frame, no pair: grey (tags masked) or colour (chroma above the plate's).
void spot_single(benchmark::State& state, const Scene& s) {
  vision::TagDetector detector(s.fixture);
  std::vector<std::vector<vision::TagDetection>> tags;
  for (const auto& f : s.frames) tags.push_back(detector.detect(f.on));
  std::size_t i = 0;
  double error_px = 0;
  int found = 0;
  for (auto _ : state) {
    const std::size_t k = i++ % s.frames.size();
    const auto spot = vision::locate_laser_spot_single(s.frames[k].on, tags[k]);
    benchmark::DoNotOptimize(spot);
    if (i <= s.frames.size() && spot.spot) {
      error_px += (spot.spot->pixel_px -
                   *vision::project_fixture_point(s.camera, s.frames[k].T_camera_fixture, s.frames[k].spot_fixture_mm))
                      .norm();
      ++found;
    }
  }
  state.counters["spots_found"] = found;
  state.counters["spot_err_px"] = found ? error_px / found : NAN;
}
void BM_SpotSingleGrey(benchmark::State& state) { spot_single(state, scene()); }
void BM_SpotSingleColour(benchmark::State& state) { spot_single(state, colour_scene()); }
BENCHMARK(BM_SpotSingleGrey)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SpotSingleColour)->Unit(benchmark::kMillisecond);

/// OpenCV's aruco on the same frames. Its corners go clockwise from the
/// marker's top-left as aruco draws it (rotated 180° from AprilTag's upright,
/// CONTRACT.md §4); the corner RMS uses the order that matches best.
void BM_ArucoApriltag36h11(benchmark::State& state) {
  const Scene& s = scene();
  const auto dictionary = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
  auto parameters = cv::aruco::DetectorParameters::create();
  parameters->cornerRefinementMethod =
      state.range(0) == 0 ? cv::aruco::CORNER_REFINE_SUBPIX : cv::aruco::CORNER_REFINE_APRILTAG;
  Accuracy accuracy;
  std::size_t i = 0;
  for (auto _ : state) {
    const Frame& f = s.frames[i++ % s.frames.size()];
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(f.on, dictionary, corners, ids, parameters);
    if (i <= s.frames.size()) {
      for (std::size_t m = 0; m < ids.size(); ++m) {
        const auto truth_fixture = tag_corners(s.fixture, ids[m]);
        if (truth_fixture[0].isZero() && truth_fixture[2].isZero()) continue;
        // aruco goes clockwise on the image, the contract counter-clockwise:
        // try both directions and every start.
        double best = INFINITY;
        for (int shift = 0; shift < 8; ++shift) {
          double sq = 0;
          for (int k = 0; k < 4; ++k) {
            const auto& c = corners[m][shift < 4 ? (k + shift) % 4 : (shift - k + 4) % 4];
            sq += (Eigen::Vector2d(c.x, c.y) -
                   *vision::project_fixture_point(s.camera, f.T_camera_fixture, truth_fixture[k]))
                      .squaredNorm();
          }
          best = std::min(best, sq);
        }
        accuracy.corner_sq += best;
        accuracy.corners += 4;
      }
    }
  }
  accuracy.report(state);
}
BENCHMARK(BM_ArucoApriltag36h11)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
