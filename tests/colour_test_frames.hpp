#pragma once
// An independent renderer of colour camera frames for the vision tests,
// written apart from sim::CameraRenderer (none of its code or conventions
// beyond the contract's): a flat plate of a given colour carrying tag36h11
// labels (codes from libapriltag's table), seen by a pinhole camera, under a
// lighting gradient, with lamps (over-exposed white discs with a glow),
// specular glints (neutral Gaussian highlights), laser spots (Gaussians of
// the laser's sensor response, clipped where they over-expose), optical blur,
// sensor blooming (the charge above full well spread to the neighbours, all
// channels alike), Gaussian noise and 8-bit clipping. Everything is known
// exactly: the spot centres, the tag corners (pinhole projections of the
// drawing) and the pose.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <opencv2/imgproc.hpp>

#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::test::colour {

/// Linear, unclipped light in sensor levels (255 = full well), RGB order.
using Rgb = Eigen::Vector3d;

struct Spot {
  Eigen::Vector2d centre_px;  ///< the truth: the Gaussian's centre (OpenCV pixel convention)
  double sigma_px = 2.0;
  double peak = 800.0;        ///< laser-channel level at the centre before clipping
};
struct Lamp {
  Eigen::Vector2d centre_px;
  double radius_px = 12.0;
  double level = 600.0;       ///< every channel, inside the disc (over-exposed)
  double glow = 60.0;         ///< Gaussian halo of sigma = radius
};
struct Glint {
  Eigen::Vector2d centre_px;
  double sigma_px = 2.0;
  double peak = 300.0;        ///< every channel
};

struct FrameSpec {
  Eigen::Isometry3d T_camera_fixture = Eigen::Isometry3d::Identity();
  Rgb plate_albedo = Rgb(0.5, 0.5, 0.5);
  double label_white = 0.93, label_black = 0.05;  ///< the printed tags (neutral)
  double background_level = 35.0;                 ///< beyond the plate
  double plate_margin_mm = 18.0;                  ///< plate beyond the tags' labels
  double exposure = 230.0;                        ///< level of albedo 1 at the image centre
  Eigen::Vector2d gradient = Eigen::Vector2d(0.16, -0.10);  ///< relative light change across x, y
  Rgb laser_response = Rgb(1.0, 0.10, 0.04);      ///< a red laser through a Bayer sensor's filters
  std::vector<Spot> spots;
  std::vector<Lamp> lamps;
  std::vector<Glint> glints;
  double blur_sigma_px = 0.7;
  double bloom_fraction = 0.03, bloom_sigma_px = 2.5;
  double noise = 1.5;  ///< 1-sigma per channel, levels
  std::uint64_t seed = 1;
};

/// libapriltag's tag36h11 code with its white ring: 10 x 10, row 0 on top.
inline std::vector<std::uint8_t> tag_code(int id) {
  apriltag_family_t* family = tag36h11_create();
  image_u8_t* image = apriltag_to_image(family, static_cast<uint32_t>(id));
  std::vector<std::uint8_t> cells(100);
  for (int r = 0; r < 10; ++r)
    for (int c = 0; c < 10; ++c) cells[static_cast<std::size_t>(r * 10 + c)] = image->buf[r * image->stride + c];
  std::free(image->buf);
  std::free(image);
  tag36h11_destroy(family);
  return cells;
}

class ColourFrameRenderer {
 public:
  ColourFrameRenderer(vision::CameraModel pinhole, kinematics::Fixture fixture)
      : camera_(std::move(pinhole)), fixture_(std::move(fixture)) {
    for (const auto& tag : fixture_.tags) {
      codes_.push_back(tag_code(tag.id));
      const Eigen::Isometry3d T_tag_fixture = tag.T_fixture_tag.inverse();
      Eigen::Matrix<double, 2, 3> A;
      A << T_tag_fixture.linear().topLeftCorner<2, 2>(), T_tag_fixture.translation().head<2>();
      in_plane_.push_back(A);
    }
    lo_ = Eigen::Vector2d::Constant(1e300), hi_ = -lo_;
    for (const auto& tag : fixture_.tags) {
      const double h = 0.5 * tag.size_mm * 10.0 / 8.0;
      for (double sx : {-h, h})
        for (double sy : {-h, h}) {
          const Eigen::Vector3d p = tag.T_fixture_tag * Eigen::Vector3d(sx, sy, 0);
          lo_ = lo_.cwiseMin(p.head<2>()), hi_ = hi_.cwiseMax(p.head<2>());
        }
    }
  }

  /// Pinhole projection of a fixture point (the truth for corners and spots).
  Eigen::Vector2d project(const Eigen::Isometry3d& T_camera_fixture, const Eigen::Vector3d& p_fixture) const {
    const Eigen::Vector3d p = T_camera_fixture * p_fixture;
    return {camera_.fx_px * p.x() / p.z() + camera_.cx_px, camera_.fy_px * p.y() / p.z() + camera_.cy_px};
  }
  /// The plate's rectangle in fixture coordinates (x_min, y_min), (x_max, y_max).
  std::pair<Eigen::Vector2d, Eigen::Vector2d> plate(double margin_mm) const {
    return {lo_ - Eigen::Vector2d::Constant(margin_mm), hi_ + Eigen::Vector2d::Constant(margin_mm)};
  }
  /// Where the plate point under pixel (u, v) lies (fixture z = 0).
  Eigen::Vector2d plate_point(const Eigen::Isometry3d& T_camera_fixture, double u, double v) const {
    return plate_point_from(T_camera_fixture.inverse(), u, v);
  }
  Eigen::Vector2d plate_point_from(const Eigen::Isometry3d& T_fixture_camera, double u, double v) const {
    const Eigen::Vector3d d = T_fixture_camera.linear() *
                              Eigen::Vector3d((u - camera_.cx_px) / camera_.fx_px, (v - camera_.cy_px) / camera_.fy_px, 1);
    const Eigen::Vector3d o = T_fixture_camera.translation();
    return (o - o.z() / d.z() * d).head<2>();
  }

  /// The frame, CV_8UC3 in OpenCV's BGR order.
  cv::Mat render(const FrameSpec& s) const {
    const int W = camera_.width_px, H = camera_.height_px;
    cv::Mat linear(H, W, CV_32FC3);
    shade_surfaces(s, linear);
    add_lights(s, linear);
    if (s.blur_sigma_px > 0) cv::GaussianBlur(linear, linear, cv::Size(0, 0), s.blur_sigma_px);
    bloom_and_noise(s, linear);
    cv::Mat rgb8, bgr8;
    linear.convertTo(rgb8, CV_8UC3);  // rounds and clips at 0 and 255
    cv::cvtColor(rgb8, bgr8, cv::COLOR_RGB2BGR);
    return bgr8;
  }

 private:
  // 0 background, 1 plate, 2 label white, 3 label black.
  // The tags are looked at only inside their bounding box (lo_, hi_, which
  // holds every label), each through the in-plane part of T_tag_fixture
  // (the plate point has z = 0): the same sums as the full transform.
  int material(const Eigen::Vector2d& q, const FrameSpec& s) const {
    const bool near_tags = q.x() >= lo_.x() && q.x() <= hi_.x() && q.y() >= lo_.y() && q.y() <= hi_.y();
    for (std::size_t i = 0; near_tags && i < fixture_.tags.size(); ++i) {
      const auto& tag = fixture_.tags[i];
      const Eigen::Matrix<double, 2, 3>& A = in_plane_[i];
      const Eigen::Vector2d local(A(0, 0) * q.x() + A(0, 1) * q.y() + A(0, 2), A(1, 0) * q.x() + A(1, 1) * q.y() + A(1, 2));
      const double cell = tag.size_mm / 8.0, half = 5.0 * cell;
      if (std::abs(local.x()) >= half || std::abs(local.y()) >= half) continue;
      const int col = std::min(9, static_cast<int>((local.x() + half) / cell));
      const int row = std::min(9, static_cast<int>((half - local.y()) / cell));
      return codes_[i][static_cast<std::size_t>(row * 10 + col)] ? 2 : 3;
    }
    const auto [lo, hi] = plate(s.plate_margin_mm);
    return (q.x() > lo.x() && q.x() < hi.x() && q.y() > lo.y() && q.y() < hi.y()) ? 1 : 0;
  }

  Rgb albedo(int m, const FrameSpec& s) const {
    switch (m) {
      case 1: return s.plate_albedo;
      case 2: return Rgb::Constant(s.label_white);
      case 3: return Rgb::Constant(s.label_black);
      default: return Rgb::Constant(s.background_level / s.exposure);
    }
  }

  // Area-weighted albedo per pixel: pixels whose four corners see one
  // material take it; the others average 64 jittered samples.
  void shade_surfaces(const FrameSpec& s, cv::Mat& linear) const {
    const int W = camera_.width_px, H = camera_.height_px;
    const Eigen::Isometry3d T_fixture_camera = s.T_camera_fixture.inverse();
    std::vector<int> corner(static_cast<std::size_t>((W + 1) * (H + 1)));
    for (int j = 0; j <= H; ++j)
      for (int i = 0; i <= W; ++i)
        corner[static_cast<std::size_t>(j * (W + 1) + i)] = material(plate_point_from(T_fixture_camera, i - 0.5, j - 0.5), s);
    std::mt19937 jitter(7);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (int r = 0; r < H; ++r)
      for (int c = 0; c < W; ++c) {
        const std::size_t i00 = static_cast<std::size_t>(r * (W + 1) + c);
        const int m = corner[i00];
        Rgb a;
        if (m == corner[i00 + 1] && m == corner[i00 + W + 1] && m == corner[i00 + W + 2]) {
          a = albedo(m, s);
        } else {
          a.setZero();
          for (int k = 0; k < 64; ++k) {
            const double u = c - 0.5 + (k % 8 + unit(jitter)) / 8.0, v = r - 0.5 + (k / 8 + unit(jitter)) / 8.0;
            a += albedo(material(plate_point_from(T_fixture_camera, u, v), s), s);
          }
          a /= 64.0;
        }
        const double light = s.exposure * (1 + s.gradient.x() * ((c + 0.5) / W - 0.5)) *
                             (1 + s.gradient.y() * ((r + 0.5) / H - 0.5));
        linear.at<cv::Vec3f>(r, c) = cv::Vec3f(float(light * a[0]), float(light * a[1]), float(light * a[2]));
      }
  }

  template <typename F> static void add_near(cv::Mat& linear, const Eigen::Vector2d& centre, double reach, F&& add) {
    const int c0 = std::max(0, int(std::floor(centre.x() - reach))), c1 = std::min(linear.cols - 1, int(std::ceil(centre.x() + reach)));
    const int r0 = std::max(0, int(std::floor(centre.y() - reach))), r1 = std::min(linear.rows - 1, int(std::ceil(centre.y() + reach)));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) {
        Rgb extra = add((Eigen::Vector2d(c, r) - centre).norm());
        cv::Vec3f& px = linear.at<cv::Vec3f>(r, c);
        for (int k = 0; k < 3; ++k) px[k] += float(extra[k]);
      }
  }

  void add_lights(const FrameSpec& s, cv::Mat& linear) const {
    for (const auto& spot : s.spots)
      add_near(linear, spot.centre_px, 6 * spot.sigma_px, [&](double d) {
        return Rgb(spot.peak * std::exp(-0.5 * d * d / (spot.sigma_px * spot.sigma_px)) * s.laser_response);
      });
    for (const auto& g : s.glints)
      add_near(linear, g.centre_px, 6 * g.sigma_px, [&](double d) {
        return Rgb::Constant(g.peak * std::exp(-0.5 * d * d / (g.sigma_px * g.sigma_px)));
      });
    for (const auto& lamp : s.lamps)
      add_near(linear, lamp.centre_px, 4 * lamp.radius_px, [&](double d) {
        const double cover = std::clamp(lamp.radius_px - d + 0.5, 0.0, 1.0);
        const double glow = lamp.glow * std::exp(-0.5 * d * d / (lamp.radius_px * lamp.radius_px));
        return Rgb::Constant(cover * lamp.level + glow);
      });
  }

  void bloom_and_noise(const FrameSpec& s, cv::Mat& linear) const {
    if (s.bloom_fraction > 0) {
      cv::Mat excess(linear.size(), CV_32FC1, cv::Scalar(0));
      for (int r = 0; r < linear.rows; ++r)
        for (int c = 0; c < linear.cols; ++c) {
          const cv::Vec3f& px = linear.at<cv::Vec3f>(r, c);
          float e = 0;
          for (int k = 0; k < 3; ++k) e += std::max(0.0f, px[k] - 255.0f);
          excess.at<float>(r, c) = e;
        }
      cv::GaussianBlur(excess, excess, cv::Size(0, 0), s.bloom_sigma_px);
      for (int r = 0; r < linear.rows; ++r)
        for (int c = 0; c < linear.cols; ++c) {
          const float b = float(s.bloom_fraction) * excess.at<float>(r, c);
          cv::Vec3f& px = linear.at<cv::Vec3f>(r, c);
          for (int k = 0; k < 3; ++k) px[k] += b;
        }
    }
    if (s.noise > 0) {
      cv::Mat noise(linear.size(), CV_32FC3);
      cv::RNG rng(s.seed);
      rng.fill(noise, cv::RNG::NORMAL, 0.0, s.noise);
      linear += noise;
    }
  }

  vision::CameraModel camera_;
  kinematics::Fixture fixture_;
  std::vector<std::vector<std::uint8_t>> codes_;
  std::vector<Eigen::Matrix<double, 2, 3>> in_plane_;  // per tag: fixture (x, y, 1) to the tag frame's (x, y)
  Eigen::Vector2d lo_, hi_;
};

}  // namespace pointcal::test::colour
