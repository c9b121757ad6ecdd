#include "pointcal/sim/camera_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <opencv2/imgproc.hpp>

namespace pointcal::sim {
namespace {

// libapriltag's family, created once and released at exit.
struct Tag36h11Family {
  apriltag_family_t* family = tag36h11_create();
  ~Tag36h11Family() { tag36h11_destroy(family); }
};
apriltag_family_t* tag36h11_family() {
  static Tag36h11Family holder;
  return holder.family;
}

// Plumb-bob distortion of normalised coordinates and its Jacobian.
void distort(const std::array<double, 5>& k, double x, double y, double& xd, double& yd, Eigen::Matrix2d& J) {
  const double k1 = k[0], k2 = k[1], p1 = k[2], p2 = k[3], k3 = k[4];
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double dradial = k1 + r2 * (2 * k2 + 3 * k3 * r2);
  xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  J(0, 0) = radial + 2 * x * x * dradial + 2 * p1 * y + 6 * p2 * x;
  J(0, 1) = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y;
  J(1, 0) = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y;
  J(1, 1) = radial + 2 * y * y * dradial + 6 * p1 * y + 2 * p2 * x;
}

// Newton inversion of the distortion from `start`; NaN where it does not
// converge (beyond the fold of a strongly distorted model).
Eigen::Vector2d undistort(const std::array<double, 5>& k, const Eigen::Vector2d& target, Eigen::Vector2d start) {
  Eigen::Vector2d xy = start;
  for (int it = 0; it < 50; ++it) {
    double xd, yd;
    Eigen::Matrix2d J;
    distort(k, xy.x(), xy.y(), xd, yd, J);
    const Eigen::Vector2d r(xd - target.x(), yd - target.y());
    if (r.norm() < 1e-13) return xy;  // 1e-13 normalised = 1e-10 px
    if (!(J.determinant() > 0)) break;
    xy -= J.inverse() * r;
  }
  double xd, yd;
  Eigen::Matrix2d J;
  distort(k, xy.x(), xy.y(), xd, yd, J);
  if ((Eigen::Vector2d(xd, yd) - target).norm() < 1e-11 && J.determinant() > 0) return xy;
  return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
}

enum class PanelKind { plate, psd, tag };

// A planar, rectangular part of the fixture in the camera frame.
struct Panel {
  PanelKind kind;
  Eigen::Matrix3d R_panel_camera;  // camera -> panel rotation
  Eigen::Vector3d origin_panel;    // R_panel_camera * origin_camera
  Eigen::Vector3d normal_camera;
  double normal_dot_origin;
  Eigen::Vector2d centre_mm, half_mm;  // extent in panel coordinates
  Eigen::Vector2d inner_half_mm;       // PSD active area
  int priority;                        // wins over coplanar lower priorities
  std::vector<std::uint8_t> cells;     // tag code, row 0 on top
  int total_width = 0;
  double cell_mm = 0.0;
  double albedo[3];                    // main, dark, back face
};

struct Hit {
  int material = -1;  // panel * 3 + {0 main, 1 dark, 2 back}; -1 nothing
  double t = 0;
  double cos_incidence = 1;
};

Hit cast(const std::vector<Panel>& panels, const Eigen::Vector3d& d) {
  Hit best;
  double best_t = std::numeric_limits<double>::infinity();
  int best_priority = -1;
  for (std::size_t i = 0; i < panels.size(); ++i) {
    const Panel& p = panels[i];
    const double denom = p.normal_camera.dot(d);
    if (std::abs(denom) < 1e-12) continue;
    const double t = p.normal_dot_origin / denom;
    if (!(t > 0)) continue;
    const bool nearer = t < best_t * (1 - 1e-9);
    const bool coplanar_higher = t <= best_t * (1 + 1e-9) && p.priority > best_priority;
    if (!nearer && !coplanar_higher) continue;
    const Eigen::Vector3d local = t * (p.R_panel_camera * d) - p.origin_panel;
    const double x = local.x() - p.centre_mm.x(), y = local.y() - p.centre_mm.y();
    if (std::abs(x) > p.half_mm.x() || std::abs(y) > p.half_mm.y()) continue;
    int sub = 0;
    if (denom > 0) {
      sub = 2;  // seen from behind
    } else if (p.kind == PanelKind::psd) {
      sub = (std::abs(x) <= p.inner_half_mm.x() && std::abs(y) <= p.inner_half_mm.y()) ? 1 : 0;
    } else if (p.kind == PanelKind::tag) {
      const int col = std::clamp(static_cast<int>(std::floor((x + p.half_mm.x()) / p.cell_mm)), 0, p.total_width - 1);
      const int row = std::clamp(static_cast<int>(std::floor((p.half_mm.y() - y) / p.cell_mm)), 0, p.total_width - 1);
      sub = p.cells[row * p.total_width + col] ? 0 : 1;
    }
    best_t = t;
    best_priority = p.priority;
    best.material = static_cast<int>(i) * 3 + sub;
    best.t = t;
    best.cos_incidence = std::abs(denom) / d.norm();
  }
  return best;
}

Panel make_panel(PanelKind kind, const Eigen::Isometry3d& T_camera_panel, const Eigen::Vector2d& centre_mm,
                 const Eigen::Vector2d& half_mm, int priority) {
  Panel p;
  p.kind = kind;
  p.R_panel_camera = T_camera_panel.linear().transpose();
  p.origin_panel = p.R_panel_camera * T_camera_panel.translation();
  p.normal_camera = T_camera_panel.linear().col(2);
  p.normal_dot_origin = p.normal_camera.dot(T_camera_panel.translation());
  p.centre_mm = centre_mm;
  p.half_mm = half_mm;
  p.inner_half_mm = half_mm;
  p.priority = priority;
  return p;
}

void check_options(const RenderOptions& o) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("render options: " + what); };
  if (o.supersampling < 1 || o.supersampling > 64) bad("supersampling must be in 1..64");
  for (double v : {o.plate_margin_mm, o.psd_housing_margin_mm, o.exposure_grey, o.plate_albedo,
                   o.tag_black_albedo, o.tag_white_albedo, o.psd_window_albedo, o.psd_housing_albedo,
                   o.back_face_albedo, o.background_grey, o.ambient_fraction, o.spot_peak_grey, o.blur_sigma_px,
                   o.noise_grey}) {
    if (!std::isfinite(v) || v < 0) bad("every level, albedo, margin and sigma must be finite and >= 0");
  }
  if (!(o.spot_sigma_mm > 0) || !std::isfinite(o.spot_sigma_mm)) bad("spot_sigma_mm must be > 0");
  if (!o.lighting_gradient.allFinite()) bad("lighting_gradient must be finite");
  for (const auto& l : o.lamps)
    if (!l.centre_px.allFinite() || !(l.radius_px > 0) || !std::isfinite(l.radius_px) || !std::isfinite(l.grey) ||
        !std::isfinite(l.glow_grey) || l.grey < 0 || l.glow_grey < 0)
      bad("a lamp needs a finite centre, radius > 0 and levels >= 0");
  for (const auto& g : o.glints)
    if (!g.centre_px.allFinite() || !(g.sigma_px > 0) || !std::isfinite(g.sigma_px) || !std::isfinite(g.peak_grey) ||
        g.peak_grey < 0)
      bad("a glint needs a finite centre, sigma > 0 and a level >= 0");
  if (o.colour)
    for (double v : {o.colour->plate_rgb.x(), o.colour->plate_rgb.y(), o.colour->plate_rgb.z(), o.colour->laser_rgb.x(),
                     o.colour->laser_rgb.y(), o.colour->laser_rgb.z()})
      if (!std::isfinite(v) || v < 0) bad("colour factors must be finite and >= 0");
  if (o.plate_bounds_mm) {
    const Eigen::Vector4d& b = *o.plate_bounds_mm;
    if (!b.allFinite() || !(b[0] < b[1]) || !(b[2] < b[3])) bad("plate_bounds_mm must be finite with min < max");
  }
}

/// Lamps and glints: neutral light added in image space.
void add_image_lights(cv::Mat& image, const RenderOptions& o) {
  auto add_near = [&](const Eigen::Vector2d& centre, double reach, auto&& level) {
    const int c0 = std::max(0, static_cast<int>(std::floor(centre.x() - reach)));
    const int c1 = std::min(image.cols - 1, static_cast<int>(std::ceil(centre.x() + reach)));
    const int r0 = std::max(0, static_cast<int>(std::floor(centre.y() - reach)));
    const int r1 = std::min(image.rows - 1, static_cast<int>(std::ceil(centre.y() + reach)));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) image.at<double>(r, c) += level(std::hypot(c - centre.x(), r - centre.y()));
  };
  for (const auto& l : o.lamps)
    add_near(l.centre_px, 4 * l.radius_px, [&](double d) {
      const double cover = std::clamp(l.radius_px - d + 0.5, 0.0, 1.0);  // anti-aliased rim
      return cover * l.grey + l.glow_grey * std::exp(-0.5 * d * d / (l.radius_px * l.radius_px));
    });
  for (const auto& g : o.glints)
    add_near(g.centre_px, 5 * g.sigma_px,
             [&](double d) { return g.peak_grey * std::exp(-0.5 * d * d / (g.sigma_px * g.sigma_px)); });
}

// The plate (priority 0), sized by plate_bounds.
Panel plate_panel(const Eigen::Isometry3d& T_camera_fixture, const kinematics::Fixture& fixture,
                  const RenderOptions& o) {
  const Eigen::Vector4d b = plate_bounds(fixture, o);
  Panel p = make_panel(PanelKind::plate, T_camera_fixture, Eigen::Vector2d(0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])),
                       Eigen::Vector2d(0.5 * (b[1] - b[0]), 0.5 * (b[3] - b[2])), 0);
  p.albedo[0] = p.albedo[1] = o.plate_albedo;
  p.albedo[2] = o.back_face_albedo;
  return p;
}

// A PSD housing with its window (priority 1).
Panel psd_panel(const Eigen::Isometry3d& T_camera_fixture, const kinematics::Psd& psd, const RenderOptions& o) {
  const Eigen::Vector2d inner = 0.5 * psd.active_size_mm;
  Panel p = make_panel(PanelKind::psd, T_camera_fixture * psd.T_fixture_psd, Eigen::Vector2d::Zero(),
                       inner + Eigen::Vector2d::Constant(o.psd_housing_margin_mm), 1);
  p.inner_half_mm = inner;
  p.albedo[0] = o.psd_housing_albedo;
  p.albedo[1] = o.psd_window_albedo;
  p.albedo[2] = o.back_face_albedo;
  return p;
}

// A tag36h11 tag with its code cells (priority 2); throws for another family or a size <= 0.
Panel tag_panel(const Eigen::Isometry3d& T_camera_fixture, const kinematics::FixtureTag& tag, const RenderOptions& o) {
  if (tag.family != "tag36h11")
    throw std::invalid_argument("render: tag " + std::to_string(tag.id) + " has family '" + tag.family +
                                "', only tag36h11 is drawn");
  if (!(tag.size_mm > 0)) throw std::invalid_argument("render: tag " + std::to_string(tag.id) + " has size <= 0");
  int total = 0, black = 0;
  std::vector<std::uint8_t> cells = tag36h11_cells(tag.id, total, black);
  const double cell = tag.size_mm / black;
  Panel p = make_panel(PanelKind::tag, T_camera_fixture * tag.T_fixture_tag, Eigen::Vector2d::Zero(),
                       Eigen::Vector2d::Constant(0.5 * total * cell), 2);
  p.cells = std::move(cells);
  p.total_width = total;
  p.cell_mm = cell;
  p.albedo[0] = o.tag_white_albedo;
  p.albedo[1] = o.tag_black_albedo;
  p.albedo[2] = o.back_face_albedo;
  return p;
}

// The parts: the plate (priority 0), PSD housings with their windows (1), tags (2).
std::vector<Panel> make_panels(const Eigen::Isometry3d& T_camera_fixture, const kinematics::Fixture& fixture,
                               const RenderOptions& o) {
  std::vector<Panel> panels;
  panels.push_back(plate_panel(T_camera_fixture, fixture, o));
  for (const auto& psd : fixture.psds) panels.push_back(psd_panel(T_camera_fixture, psd, o));
  for (const auto& tag : fixture.tags) panels.push_back(tag_panel(T_camera_fixture, tag, o));
  return panels;
}

// The laser spots in the camera frame, each with its peak grey and Gaussian fall-off.
struct Spots {
  std::vector<Eigen::Vector3d> camera;
  std::vector<double> peak;
  double reach2 = 0;          // squared distance beyond which a spot adds nothing
  double inv_two_sigma2 = 0;  // 1 / (2 sigma^2)

  // The grey all spots add at the camera-frame point p.
  double term(const Eigen::Vector3d& p) const {
    double sum = 0;
    for (std::size_t k = 0; k < camera.size(); ++k) {
      const double r2 = (p - camera[k]).squaredNorm();
      if (r2 < reach2) sum += peak[k] * std::exp(-r2 * inv_two_sigma2);
    }
    return sum;
  }
};

// Checks the spots and moves them into the camera frame.
Spots make_spots(const Eigen::Isometry3d& T_camera_fixture, const std::vector<LaserSpot>& spots,
                 const RenderOptions& o) {
  Spots out;
  for (const auto& s : spots) {
    if (!s.position_fixture_mm.allFinite() || !std::isfinite(s.intensity) || s.intensity < 0)
      throw std::invalid_argument("render: laser spot with non-finite position or negative intensity");
    out.camera.push_back(T_camera_fixture * s.position_fixture_mm);
    out.peak.push_back(o.spot_peak_grey * s.intensity);
  }
  out.reach2 = std::pow(5.0 * o.spot_sigma_mm, 2);
  out.inv_two_sigma2 = 1.0 / (2.0 * o.spot_sigma_mm * o.spot_sigma_mm);
  return out;
}

// What a frame shows: the parts, the spots on them and the ambient share of the light.
struct Scene {
  std::vector<Panel> panels;
  Spots spots;
  double ambient = 0;
};

// Grey of one sample before the image-space light gradient: surface term (-1: no part) and spot term.
void shade(const Scene& scene, const Eigen::Vector3d& d, double& surface, double& spot) {
  const Hit h = cast(scene.panels, d);
  if (h.material < 0) {
    surface = -1;
    spot = 0;
    return;
  }
  const Panel& p = scene.panels[h.material / 3];
  surface = p.albedo[h.material % 3] * (scene.ambient + (1 - scene.ambient) * h.cos_incidence);
  spot = scene.spots.camera.empty() ? 0.0 : scene.spots.term(h.t * d);
}

// What lies at each pixel corner: its material (-2: no ray) and whether a spot is near it.
struct Corners {
  std::vector<int> material;
  std::vector<std::uint8_t> near_spot;
};

// Materials at every pixel corner decide where to supersample.
Corners classify_corners(const Scene& scene, const std::vector<Eigen::Vector2d>& corner_xy) {
  Corners corners;
  corners.material.resize(corner_xy.size());
  corners.near_spot.assign(corner_xy.size(), 0);
  for (std::size_t idx = 0; idx < corner_xy.size(); ++idx) {
    const Eigen::Vector2d& xy = corner_xy[idx];
    if (!xy.allFinite()) {
      corners.material[idx] = -2;
      continue;
    }
    const Eigen::Vector3d d(xy.x(), xy.y(), 1.0);
    const Hit h = cast(scene.panels, d);
    corners.material[idx] = h.material;
    if (h.material >= 0 && !scene.spots.camera.empty()) {
      const Eigen::Vector3d p = h.t * d;
      for (const auto& s : scene.spots.camera)
        if ((p - s).squaredNorm() < scene.spots.reach2) corners.near_spot[idx] = 1;
    }
  }
  return corners;
}

// A pixel one part (material m, < 0: none) covers whole: shaded at its centre xy on that part alone.
double flat_pixel_grey(const Scene& scene, int m, const Eigen::Vector2d& xy, double light, const RenderOptions& o) {
  const Eigen::Vector3d d(xy.x(), xy.y(), 1.0);
  if (m < 0) return o.background_grey;
  const Panel& p = scene.panels[m / 3];
  const double cos_incidence = std::abs(p.normal_camera.dot(d)) / d.norm();
  return light * o.exposure_grey * p.albedo[m % 3] * (scene.ambient + (1 - scene.ambient) * cos_incidence);
}

// A pixel across an edge or near a spot: the mean of n*n samples between its corners a, bb (top), cc, dd (bottom).
double sampled_pixel_grey(const Scene& scene, const Eigen::Vector2d& a, const Eigen::Vector2d& bb,
                          const Eigen::Vector2d& cc, const Eigen::Vector2d& dd, double light, const RenderOptions& o) {
  const int n = o.supersampling;
  const int count = n * n;
  double sum = 0;
  for (int s = 0; s < count; ++s) {
    const double fx = (s + 0.5) / count;
    const double fy = std::fmod(0.5 + s * 0.6180339887498949, 1.0);
    const Eigen::Vector2d xy = (1 - fy) * ((1 - fx) * a + fx * bb) + fy * ((1 - fx) * cc + fx * dd);
    double surface, spot;
    shade(scene, Eigen::Vector3d(xy.x(), xy.y(), 1.0), surface, spot);
    sum += surface < 0 ? o.background_grey : light * o.exposure_grey * surface + spot;
  }
  return sum / count;
}

// One pixel's grey from its corners (i00 top-left in a grid grid_w corners wide) at the light level `light`.
double pixel_grey(const Scene& scene, const std::vector<Eigen::Vector2d>& corner_xy, const Corners& corners, int grid_w,
                  std::size_t i00, double light, const RenderOptions& o) {
  const std::size_t i10 = i00 + 1, i01 = i00 + grid_w, i11 = i01 + 1;
  const std::vector<int>& material = corners.material;
  const std::vector<std::uint8_t>& near_spot = corners.near_spot;
  const int m = material[i00];
  const bool invalid = m == -2 || material[i10] == -2 || material[i01] == -2 || material[i11] == -2;
  if (invalid) return o.background_grey;
  const Eigen::Vector2d &a = corner_xy[i00], &bb = corner_xy[i10], &cc = corner_xy[i01], &dd = corner_xy[i11];
  const bool uniform = m == material[i10] && m == material[i01] && m == material[i11] &&
                       !(near_spot[i00] | near_spot[i10] | near_spot[i01] | near_spot[i11]);
  // n*n samples on a rank-1 lattice (x stratified in n*n steps, y by the golden
  // ratio): unlike a square grid it resolves an axis-aligned edge to 1/(n*n) px.
  if (uniform) return flat_pixel_grey(scene, m, 0.25 * (a + bb + cc + dd), light, o);
  return sampled_pixel_grey(scene, a, bb, cc, dd, light, o);
}

// The W x H image of the scene under the light gradient, before the image-space effects.
cv::Mat shade_image(const Scene& scene, const std::vector<Eigen::Vector2d>& corner_xy, const Corners& corners,
                    int grid_w, int W, int H, const RenderOptions& o) {
  cv::Mat image(H, W, CV_64FC1);
  for (int r = 0; r < H; ++r) {
    double* row = image.ptr<double>(r);
    const double light_y = 1 + o.lighting_gradient.y() * ((r + 0.5) / H - 0.5);
    for (int c = 0; c < W; ++c) {
      const std::size_t i00 = static_cast<std::size_t>(r) * grid_w + c;
      const double light = (1 + o.lighting_gradient.x() * ((c + 0.5) / W - 0.5)) * light_y;
      row[c] = pixel_grey(scene, corner_xy, corners, grid_w, i00, light, o);
    }
  }
  return image;
}

// Occluders: discs of their grey drawn over the image; throws for a non-finite one.
void draw_occluders(cv::Mat& image, const RenderOptions& o) {
  const int W = image.cols, H = image.rows;
  for (const auto& occ : o.occluders) {
    if (!occ.centre_px.allFinite() || !std::isfinite(occ.radius_px) || !std::isfinite(occ.grey))
      throw std::invalid_argument("render: non-finite occluder");
    const int c0 = std::max(0, static_cast<int>(std::floor(occ.centre_px.x() - occ.radius_px - 1)));
    const int c1 = std::min(W - 1, static_cast<int>(std::ceil(occ.centre_px.x() + occ.radius_px + 1)));
    const int r0 = std::max(0, static_cast<int>(std::floor(occ.centre_px.y() - occ.radius_px - 1)));
    const int r1 = std::min(H - 1, static_cast<int>(std::ceil(occ.centre_px.y() + occ.radius_px + 1)));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) {
        const double dist = std::hypot(c - occ.centre_px.x(), r - occ.centre_px.y());
        const double cover = std::clamp(occ.radius_px - dist + 0.5, 0.0, 1.0);  // anti-aliased rim
        double& v = image.at<double>(r, c);
        v = (1 - cover) * v + cover * occ.grey;
      }
  }
}

// Sensor noise: one normal draw per pixel, row by row, from `seed`.
void add_noise(cv::Mat& image, const RenderOptions& o, std::uint64_t seed) {
  const int W = image.cols, H = image.rows;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, o.noise_grey);
  for (int r = 0; r < H; ++r) {
    double* row = image.ptr<double>(r);
    for (int c = 0; c < W; ++c) row[c] += noise(rng);
  }
}

}  // namespace

Eigen::Vector3d laser_sensor_rgb(double wavelength_nm) {
  if (!std::isfinite(wavelength_nm) || wavelength_nm <= 0)
    throw std::invalid_argument("laser_sensor_rgb: the wavelength must be a positive number of nm");
  auto curve = [&](double centre, double sigma) {
    const double d = (wavelength_nm - centre) / sigma;
    return 0.02 + std::exp(-0.5 * d * d);
  };
  const Eigen::Vector3d rgb(curve(600, 40), curve(535, 40), curve(455, 30));
  return rgb / rgb.maxCoeff();
}

std::vector<std::uint8_t> tag36h11_cells(int tag_id, int& total_width, int& black_width) {
  apriltag_family_t* family = tag36h11_family();
  if (tag_id < 0 || tag_id >= static_cast<int>(family->ncodes)) {
    throw std::invalid_argument("tag36h11 has no id " + std::to_string(tag_id) + " (ids 0.." +
                                std::to_string(family->ncodes - 1) + ")");
  }
  image_u8_t* image = apriltag_to_image(family, tag_id);
  total_width = family->total_width;
  black_width = family->width_at_border;
  std::vector<std::uint8_t> cells(static_cast<std::size_t>(total_width * total_width));
  for (int r = 0; r < total_width; ++r)
    for (int c = 0; c < total_width; ++c) cells[r * total_width + c] = image->buf[r * image->stride + c];
  // Debian's libapriltag does not export image_u8_destroy; it is these two frees.
  std::free(image->buf);
  std::free(image);
  return cells;
}

Eigen::Vector4d plate_bounds(const kinematics::Fixture& fixture, const RenderOptions& options) {
  if (options.plate_bounds_mm) return *options.plate_bounds_mm;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  auto add = [&](const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p.head<2>());
    hi = hi.cwiseMax(p.head<2>());
  };
  for (const auto& tag : fixture.tags) {
    const double h = 0.5 * tag.size_mm * 10.0 / 8.0;  // tag36h11: 10 cells with the white ring, 8 black
    for (double sx : {-h, h})
      for (double sy : {-h, h}) add(tag.T_fixture_tag * Eigen::Vector3d(sx, sy, 0));
  }
  for (const auto& psd : fixture.psds) {
    const Eigen::Vector2d h = 0.5 * psd.active_size_mm + Eigen::Vector2d::Constant(options.psd_housing_margin_mm);
    for (double sx : {-h.x(), h.x()})
      for (double sy : {-h.y(), h.y()}) add(psd.T_fixture_psd * Eigen::Vector3d(sx, sy, 0));
  }
  if (!lo.allFinite() || !hi.allFinite())
    throw std::invalid_argument("fixture '" + fixture.name + "': no tags or PSDs to size the plate by");
  const double m = options.plate_margin_mm;
  return Eigen::Vector4d(lo.x() - m, hi.x() + m, lo.y() - m, hi.y() + m);
}

CameraRenderer::CameraRenderer(const vision::CameraModel& camera) : camera_(camera) {
  const auto& c = camera;
  if (c.width_px <= 0 || c.height_px <= 0) throw std::invalid_argument("camera: width and height must be > 0");
  if (!(c.fx_px > 0) || !(c.fy_px > 0) || !std::isfinite(c.fx_px) || !std::isfinite(c.fy_px) ||
      !std::isfinite(c.cx_px) || !std::isfinite(c.cy_px))
    throw std::invalid_argument("camera: fx, fy must be finite and > 0, cx, cy finite");
  for (double k : c.distortion)
    if (!std::isfinite(k)) throw std::invalid_argument("camera: non-finite distortion coefficient");
  grid_w_ = c.width_px + 1;
  grid_h_ = c.height_px + 1;
  xy_.resize(static_cast<std::size_t>(grid_w_) * grid_h_);
  // Pixel corner (i, j) sits at (i - 0.5, j - 0.5); each row warm-starts from its neighbour.
  for (int j = 0; j < grid_h_; ++j) {
    Eigen::Vector2d previous = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
    for (int i = 0; i < grid_w_; ++i) {
      const Eigen::Vector2d target((i - 0.5 - c.cx_px) / c.fx_px, (j - 0.5 - c.cy_px) / c.fy_px);
      Eigen::Vector2d xy = undistort(c.distortion, target, previous.allFinite() ? previous : target);
      if (!xy.allFinite()) xy = undistort(c.distortion, target, target);
      xy_[static_cast<std::size_t>(j) * grid_w_ + i] = xy;
      previous = xy;
    }
  }
}

Eigen::Vector3d CameraRenderer::pixel_ray(double u_px, double v_px) const {
  const Eigen::Vector2d target((u_px - camera_.cx_px) / camera_.fx_px, (v_px - camera_.cy_px) / camera_.fy_px);
  const Eigen::Vector2d xy = undistort(camera_.distortion, target, target);
  return Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
}

cv::Mat CameraRenderer::render(const Eigen::Isometry3d& T_camera_fixture, const kinematics::Fixture& fixture,
                               const std::vector<LaserSpot>& spots, const RenderOptions& options,
                               std::uint64_t seed) const {
  check_options(options);
  if (!options.colour) return render_grey(T_camera_fixture, fixture, spots, options, seed);
  // Colour: one grey rendering per channel (R, G, B) with that channel's
  // plate albedo and spot level, merged into OpenCV's BGR order.
  std::vector<cv::Mat> bgr(3);
  for (int k = 0; k < 3; ++k) {
    RenderOptions channel = options;
    channel.colour.reset();
    channel.plate_albedo *= options.colour->plate_rgb[k];
    channel.spot_peak_grey *= options.colour->laser_rgb[k];
    const std::uint64_t channel_seed = seed ^ (0x9e3779b97f4a7c15ULL * static_cast<std::uint64_t>(k + 1));
    bgr[static_cast<std::size_t>(2 - k)] = render_grey(T_camera_fixture, fixture, spots, channel, channel_seed);
  }
  cv::Mat out;
  cv::merge(bgr, out);
  return out;
}

cv::Mat CameraRenderer::render_grey(const Eigen::Isometry3d& T_camera_fixture, const kinematics::Fixture& fixture,
                                    const std::vector<LaserSpot>& spots, const RenderOptions& options,
                                    std::uint64_t seed) const {
  if (!T_camera_fixture.matrix().allFinite()) throw std::invalid_argument("render: non-finite T_camera_fixture");
  const RenderOptions& o = options;
  Scene scene;
  scene.panels = make_panels(T_camera_fixture, fixture, o);
  scene.spots = make_spots(T_camera_fixture, spots, o);
  scene.ambient = std::min(o.ambient_fraction, 1.0);
  const Corners corners = classify_corners(scene, xy_);
  cv::Mat image = shade_image(scene, xy_, corners, grid_w_, camera_.width_px, camera_.height_px, o);
  draw_occluders(image, o);
  add_image_lights(image, o);
  if (o.blur_sigma_px > 0) cv::GaussianBlur(image, image, cv::Size(0, 0), o.blur_sigma_px, 0, cv::BORDER_REPLICATE);
  if (o.noise_grey > 0) add_noise(image, o, seed);
  cv::Mat out;
  image.convertTo(out, CV_8UC1);  // rounds; the sensor saturates at 0 and 255
  return out;
}

cv::Mat render_camera_image(const vision::CameraModel& camera, const Eigen::Isometry3d& T_camera_fixture,
                            const kinematics::Fixture& fixture, const std::vector<LaserSpot>& spots,
                            const RenderOptions& options, std::uint64_t seed) {
  return CameraRenderer(camera).render(T_camera_fixture, fixture, spots, options, seed);
}

}  // namespace pointcal::sim
