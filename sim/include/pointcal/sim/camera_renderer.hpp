#pragma once
/// The grey image the wrist camera sees of the fixture: the plate, its
/// tag36h11 tags (drawn from libapriltag's own code table, upright per
/// CONTRACT.md §4), the PSD windows, laser spots, lighting, blur and noise.
///
/// Rendering casts every pixel's ray (plumb-bob distortion inverted exactly)
/// onto the fixture's planar parts; pixels that straddle an edge or a spot
/// are supersampled so that edges, and hence detected tag corners, are
/// unbiased. Pixel (0, 0) is the centre of the top-left pixel (OpenCV).
/// The output is a pure function of its inputs and the seed.

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::sim {

/// A laser spot: where light meets a surface of the fixture (fixture frame,
/// mm), rendered as a Gaussian blob of `RenderOptions::spot_sigma_mm` on
/// whatever surface the camera sees there.
struct LaserSpot {
  Eigen::Vector3d position_fixture_mm = Eigen::Vector3d::Zero();
  double intensity = 1.0;  ///< relative power, 1 = the direct beam on the white plate
};

/// Something between the camera and the fixture (a cable, a hand): a disc in
/// image coordinates painted over the scene before blur and noise.
struct ImageOccluder {
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  double radius_px = 0.0;
  double grey = 30.0;  ///< its grey level, 0..255
};

/// A lamp in view (a ceiling light, a window): a disc in image coordinates
/// of `grey` (over 255: over-exposed) with a Gaussian glow of sigma =
/// radius_px, added to the scene before blur and noise; neutral (white) in
/// colour frames.
struct ImageLamp {
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  double radius_px = 10.0;
  double grey = 600.0;
  double glow_grey = 60.0;
};

/// A specular glint: a neutral Gaussian highlight added before blur and noise.
struct ImageGlint {
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  double sigma_px = 1.5;
  double peak_grey = 300.0;
};

/// Colour output: each channel is rendered as a grey frame with the plate's
/// albedo and the spot's level scaled by that channel's factor (tags, PSDs
/// and the background stay neutral), each with its own noise.
struct ColourOptions {
  Eigen::Vector3d plate_rgb = Eigen::Vector3d::Ones();  ///< plate_albedo factors, R, G, B
  /// The spot's level per channel as a fraction of spot_peak_grey, R, G, B:
  /// laser_sensor_rgb of the laser's wavelength (default: 650 nm, to 3 digits).
  Eigen::Vector3d laser_rgb = Eigen::Vector3d(1.0, 0.075, 0.042);
};

/// A colour camera's relative response (R, G, B; largest 1) to light of one
/// wavelength: Gaussian filter curves centred on 600, 535 and 455 nm (sigma
/// 40, 40 and 30 nm), plus 2 % leakage into every channel. 650 nm gives
/// about (1, 0.08, 0.04).
Eigen::Vector3d laser_sensor_rgb(double wavelength_nm);

/// How the scene looks. Albedos are fractions of `exposure_grey`, the grey
/// level of a white surface facing the camera under the reference light.
struct RenderOptions {
  /// The plate: the rectangle [x_min, x_max] x [y_min, y_max] (mm) in the
  /// fixture's z = 0 plane. Absent: the bounding box of the tags (with their
  /// white border) and PSD housings, widened by `plate_margin_mm`.
  std::optional<Eigen::Vector4d> plate_bounds_mm;
  double plate_margin_mm = 5.0;
  double psd_housing_margin_mm = 3.0;  ///< grey package border around each PSD's active area

  double exposure_grey = 235.0;
  double plate_albedo = 0.92;
  double tag_black_albedo = 0.06;
  double tag_white_albedo = 0.95;
  double psd_window_albedo = 0.10;
  double psd_housing_albedo = 0.45;
  double back_face_albedo = 0.35;  ///< a part seen from behind
  double background_grey = 45.0;   ///< where a ray meets no part of the fixture
  double ambient_fraction = 0.6;   ///< 1: flat light; 0: pure Lambert on the viewing ray

  /// Relative change of the light from the left to the right edge (x) and
  /// from the top to the bottom edge (y) of the image; 0 = uniform.
  Eigen::Vector2d lighting_gradient = Eigen::Vector2d(0.12, -0.08);

  double spot_sigma_mm = 0.35;     ///< 1-sigma radius of a laser spot on a surface
  double spot_peak_grey = 180.0;   ///< added grey at the centre of a spot of intensity 1

  std::vector<ImageOccluder> occluders;
  std::vector<ImageLamp> lamps;
  std::vector<ImageGlint> glints;
  /// Absent: a grey frame (CV_8UC1); set: a colour frame (CV_8UC3, BGR).
  std::optional<ColourOptions> colour;
  double blur_sigma_px = 0.5;      ///< Gaussian defocus; 0 = none
  double noise_grey = 1.0;         ///< 1-sigma sensor noise in grey levels; 0 = none
  int supersampling = 8;           ///< n x n samples in edge and spot pixels (n >= 1)

  /// No blur, no noise, no gradient: for geometry tests.
  static RenderOptions ideal() {
    RenderOptions o;
    o.blur_sigma_px = 0.0;
    o.noise_grey = 0.0;
    o.lighting_gradient.setZero();
    return o;
  }
};

/// A renderer for one camera: precomputes the undistorted ray of every pixel
/// corner once, so rendering many frames of the same camera is cheap.
class CameraRenderer {
 public:
  /// Throws std::invalid_argument for a camera with a non-positive size or
  /// focal length, or non-finite parameters.
  explicit CameraRenderer(const vision::CameraModel& camera);

  /// Renders the CV_8UC1 image (CV_8UC3, BGR, with options.colour) of size
  /// (camera.height_px x camera.width_px) of
  /// `fixture` at `T_camera_fixture` (maps fixture coordinates, mm, into the
  /// camera's optical frame). `spots` empty = laser off (the same scene
  /// without spots). Throws std::invalid_argument for a tag whose family is
  /// not tag36h11 or whose id is outside its code table, or bad options.
  cv::Mat render(const Eigen::Isometry3d& T_camera_fixture, const kinematics::Fixture& fixture,
                 const std::vector<LaserSpot>& spots, const RenderOptions& options, std::uint64_t seed) const;

  /// The unit ray (camera frame) through pixel (u, v): the exact inverse of
  /// the plumb-bob projection, interpolated from the precomputed grid.
  Eigen::Vector3d pixel_ray(double u_px, double v_px) const;

  const vision::CameraModel& camera() const { return camera_; }

 private:
  cv::Mat render_grey(const Eigen::Isometry3d& T_camera_fixture, const kinematics::Fixture& fixture,
                      const std::vector<LaserSpot>& spots, const RenderOptions& options, std::uint64_t seed) const;

  vision::CameraModel camera_;
  int grid_w_ = 0, grid_h_ = 0;       // pixel-corner grid: (width + 1) x (height + 1)
  std::vector<Eigen::Vector2d> xy_;   // normalised undistorted coordinates at each corner
};

/// One-shot form of CameraRenderer::render (builds the ray grid each call).
cv::Mat render_camera_image(const vision::CameraModel& camera, const Eigen::Isometry3d& T_camera_fixture,
                            const kinematics::Fixture& fixture, const std::vector<LaserSpot>& spots,
                            const RenderOptions& options, std::uint64_t seed);

/// The plate rectangle [x_min, x_max, y_min, y_max] (mm, fixture z = 0) the
/// renderer uses for `fixture` under `options`.
Eigen::Vector4d plate_bounds(const kinematics::Fixture& fixture, const RenderOptions& options);

/// The tag36h11 code of `tag_id` as printed upright: a total_width x
/// total_width grid (10 x 10, row 0 at the top, including the white border
/// ring), 255 = white, 0 = black, from libapriltag's own table.
/// Throws std::invalid_argument for an id outside the table.
std::vector<std::uint8_t> tag36h11_cells(int tag_id, int& total_width, int& black_width);

}  // namespace pointcal::sim
