#include "pointcal/vision/tag_corner_refinement.hpp"

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include <Eigen/Eigenvalues>

namespace pointcal::vision {

namespace {

/// Bilinear grey value at (x, y); nullopt-like: returns false outside the image.
inline bool sample(const cv::Mat& grey, double x, double y, double& value) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= grey.cols || y0 + 1 >= grey.rows) return false;
  const double fx = x - x0, fy = y - y0;
  const std::uint8_t* r0 = grey.ptr<std::uint8_t>(y0) + x0;
  const std::uint8_t* r1 = grey.ptr<std::uint8_t>(y0 + 1) + x0;
  value = (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
  return true;
}

/// A line as a point on it and its unit normal.
struct Line {
  Eigen::Vector2d point, normal;
};

/// Intersection of two lines; false when (nearly) parallel.
bool intersect(const Line& a, const Line& b, Eigen::Vector2d& out) {
  Eigen::Matrix2d A;
  A.row(0) = a.normal.transpose();
  A.row(1) = b.normal.transpose();
  const double det = A.determinant();
  if (!(std::abs(det) > 1e-6)) return false;
  out = A.inverse() * Eigen::Vector2d(a.normal.dot(a.point), b.normal.dot(b.point));
  return out.allFinite();
}

}  // namespace

bool refine_tag_corners(const cv::Mat& grey, std::array<Eigen::Vector2d, 4>& corners_px,
                        const CornerRefinementOptions& o) {
  if (grey.empty() || grey.type() != CV_8UC1)
    throw std::invalid_argument("tag corner refinement: image must be 8-bit, one channel");
  std::array<Eigen::Vector2d, 4> corners = corners_px;
  const double step = 0.25;  // px along the normal
  const int half = static_cast<int>(std::round(o.search_px / step));
  const int g = static_cast<int>(std::round(o.gradient_step_px / step));
  std::vector<double> profile(static_cast<std::size_t>(2 * (half + g) + 1));

  for (int iteration = 0; iteration < o.max_iterations; ++iteration) {
    const Eigen::Vector2d centre = 0.25 * (corners[0] + corners[1] + corners[2] + corners[3]);
    std::array<Line, 4> lines;
    for (int e = 0; e < 4; ++e) {
      const Eigen::Vector2d& a = corners[e];
      const Eigen::Vector2d& b = corners[(e + 1) % 4];
      const double length = (b - a).norm();
      if (!(length > 4.0)) return false;
      const Eigen::Vector2d along = (b - a) / length;
      Eigen::Vector2d normal(-along.y(), along.x());
      if (normal.dot(0.5 * (a + b) - centre) < 0) normal = -normal;  // outward: dark to bright
      // Samples every sample_spacing_px of edge, away from the corners.
      const int samples = std::max(8, static_cast<int>(length * (1 - 2 * o.corner_clearance) / o.sample_spacing_px));
      double sw = 0;
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
      std::vector<Eigen::Vector2d> points;
      points.reserve(static_cast<std::size_t>(samples));
      for (int s = 0; s < samples; ++s) {
        const double alpha = o.corner_clearance + (1 - 2 * o.corner_clearance) * (s + 0.5) / samples;
        const Eigen::Vector2d p0 = a + alpha * (b - a);
        bool inside = true;
        for (int k = -half - g; k <= half + g && inside; ++k) {
          const Eigen::Vector2d q = p0 + (k * step) * normal;
          inside = sample(grey, q.x(), q.y(), profile[static_cast<std::size_t>(k + half + g)]);
        }
        if (!inside) continue;
        // Weighted mean position of the outward (dark-to-bright) gradient.
        double mw = 0, mt = 0;
        for (int k = -half; k <= half; ++k) {
          const double grad = profile[static_cast<std::size_t>(k + half + g + g)] -
                              profile[static_cast<std::size_t>(k + half + g - g)];
          if (grad <= 0) continue;
          const double w = grad * grad;
          mw += w, mt += w * k * step;
        }
        if (!(mw > 0)) continue;
        points.push_back(p0 + (mt / mw) * normal);
      }
      if (static_cast<int>(points.size()) < std::max(4, samples / 2)) return false;
      for (const auto& p : points) mean += p;
      sw = static_cast<double>(points.size());
      mean /= sw;
      for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
      // Total least squares: the normal is the scatter's smallest eigenvector.
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
      lines[static_cast<std::size_t>(e)] = {mean, eig.eigenvectors().col(0)};
    }
    std::array<Eigen::Vector2d, 4> next;
    for (int k = 0; k < 4; ++k)
      if (!intersect(lines[static_cast<std::size_t>((k + 3) % 4)], lines[static_cast<std::size_t>(k)], next[k]))
        return false;
    double moved = 0;
    for (int k = 0; k < 4; ++k) moved = std::max(moved, (next[k] - corners[k]).norm());
    // A refinement that runs off by more than its window is not refining.
    for (int k = 0; k < 4; ++k)
      if ((next[k] - corners_px[k]).norm() > 4 * o.search_px * (iteration + 1)) return false;
    corners = next;
    if (moved < o.tolerance_px) break;
  }
  corners_px = corners;
  return true;
}

}  // namespace pointcal::vision
