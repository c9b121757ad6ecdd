// The centre of an over-exposed colour spot: circles fitted to where its
// unclipped ring crosses fixed fractions of the filled plateau, checked
// against each other and against the plateau's centroid. docs/COLOUR.md,
// "Over-exposed spot".
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <sstream>
#include <vector>

#include <Eigen/Dense>

#include "laser_spot_search.hpp"

namespace pointcal::vision::detail {
namespace {

/// The fractions of the plateau whose level sets are fitted: low enough that
/// most crossings lie between two unclipped pixels, high enough to stand far
/// above the noise (a white plate's ring reaches only ~50 levels).
constexpr std::array<double, 3> kLevels = {0.15, 0.3, 0.45};
constexpr int kMinCrossings = 12;        // per level
constexpr double kOutlierPx = 0.5;       // a crossing this far off its circle is dropped
// The checks (docs/COLOUR.md, "Over-exposed spot"). The levels alone scatter
// by up to 0.19 px (white plate, 800 spots of the test's sweep): a wider
// disagreement is not noise. The clipped pixels' centroid is biased by the
// rim's sampling (a hard disc of 3..12 px on the pixel grid: up to 0.28 px)
// and by whatever clips with the spot (the test's sweep refuses no draw at
// 1 px): farther than 1 px, the ring is not the core's.
constexpr double kLevelsAgreePx = 0.3;
constexpr double kCoreAgreesPx = 1.0;
// A core of at most this many clipped pixels (a disc of radius <= 2.5 px)
// leaves too short a ring for circles; its plateau weighs little against
// the unclipped spot around it, whose centroid then stands.
constexpr int kSmallCorePx = 20;

struct Crossing {
  Eigen::Vector2d at;  // image coordinates relative to the centroid
  int level;
  double weight;       // the pair's difference: noise moves a crossing by noise / difference
};

/// The window's signed contrast, NaN where the laser's channel clips.
struct Window {
  int size = 0;
  cv::Point origin;
  std::vector<double> value;
  double at(int r, int c) const { return value[static_cast<std::size_t>(r * size + c)]; }
};

Window read_window(const cv::Point& p, int rw, const cv::Mat& clipped_source, double saturation_level,
                   const SignedContrast& signed_at) {
  Window w;
  w.size = 2 * rw + 1;
  w.origin = p - cv::Point(rw, rw);
  w.value.resize(static_cast<std::size_t>(w.size * w.size));
  for (int r = 0; r < w.size; ++r)
    for (int c = 0; c < w.size; ++c) {
      const int y = w.origin.y + r, x = w.origin.x + c;
      w.value[static_cast<std::size_t>(r * w.size + c)] =
          clipped_source.at<std::uint8_t>(y, x) >= saturation_level ? NAN : signed_at(y, x);
    }
  return w;
}

/// Where the contrast crosses each level between two 4-neighbours, both
/// unclipped, the brighter nearer the centre (the ring falls outward):
/// linear interpolation along the pixel pair.
std::vector<Crossing> level_crossings(const Window& w, const Eigen::Vector2d& centre, double plateau) {
  std::vector<Crossing> out;
  for (int r = 0; r < w.size; ++r)
    for (int c = 0; c < w.size; ++c)
      for (const auto& [dr, dc] : {std::pair{0, 1}, std::pair{1, 0}}) {
        if (r + dr >= w.size || c + dc >= w.size) continue;
        const double a = w.at(r, c), b = w.at(r + dr, c + dc);
        if (std::isnan(a) || std::isnan(b)) continue;
        const Eigen::Vector2d pa(w.origin.x + c, w.origin.y + r), pb = pa + Eigen::Vector2d(dc, dr);
        const bool a_inner = (pa - centre).squaredNorm() < (pb - centre).squaredNorm();
        for (int k = 0; k < static_cast<int>(kLevels.size()); ++k) {
          const double level = kLevels[static_cast<std::size_t>(k)] * plateau;
          // Half-open: a pixel exactly at the level (whole-number contrast,
          // whole-number levels) counts as above it, so its pairs still cross.
          if ((a >= level) == (b >= level) || (a > b) != a_inner) continue;
          const double t = (a - level) / (a - b);
          out.push_back({pa + t * (pb - pa) - centre, k, std::abs(a - b)});
        }
      }
  return out;
}

/// A common centre and one radius per level present, least squares on the
/// distances to the circles (Gauss-Newton from the algebraic fit) over the
/// crossings marked `used`; relative to the crossings' origin.
struct Circles {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  std::array<double, kLevels.size()> radius{};
  bool ok = false;
};

Circles fit_circles(const std::vector<Crossing>& x, const std::vector<bool>& used) {
  Circles f;
  std::array<int, kLevels.size()> column;
  column.fill(-1);
  int n = 0, m = 2;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (used[i]) {
      ++n;
      int& k = column[static_cast<std::size_t>(x[i].level)];
      if (k < 0) k = m++;
    }
  if (n < m + 3) return f;
  // Algebraic: |p|^2 = 2 c.p + F_k, linear in (c, F).
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, m);
  Eigen::VectorXd y(n);
  for (std::size_t i = 0, row = 0; i < x.size(); ++i) {
    if (!used[i]) continue;
    A.row(static_cast<Eigen::Index>(row)).head<2>() = 2 * x[i].weight * x[i].at.transpose();
    A(static_cast<Eigen::Index>(row), column[static_cast<std::size_t>(x[i].level)]) = x[i].weight;
    y(static_cast<Eigen::Index>(row++)) = x[i].weight * x[i].at.squaredNorm();
  }
  const Eigen::VectorXd s = A.colPivHouseholderQr().solve(y);
  f.centre = s.head<2>();
  for (std::size_t k = 0; k < kLevels.size(); ++k)
    if (column[k] >= 0) f.radius[k] = std::sqrt(std::max(0.0, s(column[k]) + f.centre.squaredNorm()));
  // Geometric: residual |p - c| - R_k.
  for (int iteration = 0; iteration < 5; ++iteration) {
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n, m);
    Eigen::VectorXd e(n);
    for (std::size_t i = 0, row = 0; i < x.size(); ++i) {
      if (!used[i]) continue;
      const auto k = static_cast<std::size_t>(x[i].level);
      const Eigen::Vector2d d = x[i].at - f.centre;
      const double r = d.norm();
      if (!(r > 0)) return f;
      J.row(static_cast<Eigen::Index>(row)).head<2>() = -x[i].weight * d.transpose() / r;
      J(static_cast<Eigen::Index>(row), column[k]) = -x[i].weight;
      e(static_cast<Eigen::Index>(row++)) = x[i].weight * (r - f.radius[k]);
    }
    const Eigen::VectorXd step = J.colPivHouseholderQr().solve(-e);
    f.centre += step.head<2>();
    for (std::size_t k = 0; k < kLevels.size(); ++k)
      if (column[k] >= 0) f.radius[k] += step(column[k]);
  }
  f.ok = f.centre.allFinite();
  return f;
}

/// True when the level's crossings surround the centre: every octant holds one.
bool surrounds(const std::vector<Crossing>& x, const std::vector<bool>& used, int level, const Eigen::Vector2d& centre) {
  unsigned octants = 0;
  int n = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!used[i] || x[i].level != level) continue;
    const Eigen::Vector2d d = x[i].at - centre;
    const int o = static_cast<int>(std::floor((std::atan2(d.y(), d.x()) + M_PI) / (M_PI / 4))) & 7;
    octants |= 1u << o;
    ++n;
  }
  return n >= kMinCrossings && octants == 0xffu;
}

/// The spot's own clipped core: the 8-connected clipped pixels around the
/// clipped pixel nearest the window's centroid, if that one lies within
/// kCoreReachPx of it (else the spot does not clip: what clips in the window
/// is something else, a glint or a lamp beside it). Its centroid and size.
struct Core {
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();  // image coordinates
  int pixels = 0;                                      // 0: the spot's core does not clip
};
constexpr double kCoreReachPx = 1.5;

Core clipped_core(const Window& w, const Eigen::Vector2d& centroid) {
  const Eigen::Vector2d at = centroid - Eigen::Vector2d(w.origin.x, w.origin.y);
  int seed = -1;
  double nearest = kCoreReachPx;
  for (int r = 0; r < w.size; ++r)
    for (int c = 0; c < w.size; ++c)
      if (std::isnan(w.at(r, c)) && (Eigen::Vector2d(c, r) - at).norm() <= nearest) {
        nearest = (Eigen::Vector2d(c, r) - at).norm();
        seed = r * w.size + c;
      }
  Core core;
  if (seed < 0) return core;
  std::vector<bool> seen(w.value.size(), false);
  std::vector<int> todo{seed};
  seen[static_cast<std::size_t>(seed)] = true;
  while (!todo.empty()) {
    const int i = todo.back();
    todo.pop_back();
    const int r = i / w.size, c = i % w.size;
    core.centroid += Eigen::Vector2d(w.origin.x + c, w.origin.y + r);
    ++core.pixels;
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) {
        const int rr = r + dr, cc = c + dc, j = rr * w.size + cc;
        if (rr < 0 || cc < 0 || rr >= w.size || cc >= w.size || seen[static_cast<std::size_t>(j)]) continue;
        if (!std::isnan(w.at(rr, cc))) continue;
        seen[static_cast<std::size_t>(j)] = true;
        todo.push_back(j);
      }
  }
  core.centroid /= core.pixels;
  return core;
}

/// A distance in px with two decimals (a limit of 1 px is not "1" at 1.04).
std::string fmt(double value) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(2);
  out << value;
  return out.str();
}


/// One level's circle alone, its crossings off it (noise, a neighbour's
/// light) dropped twice; `used` gets the crossings kept. Not ok when they do
/// not surround the centre.
Circles fit_level(const std::vector<Crossing>& x, int level, std::vector<bool>& used) {
  for (std::size_t i = 0; i < x.size(); ++i) used[i] = x[i].level == level;
  Circles f = fit_circles(x, used);
  for (int pass = 0; pass < 2 && f.ok; ++pass) {
    for (std::size_t i = 0; i < x.size(); ++i)
      used[i] = x[i].level == level &&
                std::abs((x[i].at - f.centre).norm() - f.radius[static_cast<std::size_t>(level)]) <= kOutlierPx;
    f = fit_circles(x, used);
  }
  f.ok = f.ok && surrounds(x, used, level, f.centre);
  return f;
}

}  // namespace

ClippedCentre centre_clipped_spot(const cv::Point& p, int rw, const cv::Mat& clipped_source, double saturation_level,
                                  const SignedContrast& signed_at, double plateau, const Eigen::Vector2d& centroid) {
  const Window w = read_window(p, rw, clipped_source, saturation_level, signed_at);
  const Core core_px = clipped_core(w, centroid);
  if (core_px.pixels == 0) return {std::nullopt, "", false};  // the spot itself does not clip
  const std::vector<Crossing> x = level_crossings(w, centroid, plateau);
  // Each level alone: an independent estimate of the same centre. A level
  // whose crossings do not surround it (a thin ring: most pixel pairs there
  // straddle the clipped rim) sits out.
  std::vector<bool> all(x.size(), false), one(x.size());
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
  int surrounding = 0;
  for (int k = 0; k < static_cast<int>(kLevels.size()); ++k) {
    const Circles level = fit_level(x, k, one);
    if (!level.ok) continue;
    ++surrounding;
    lo = lo.cwiseMin(level.centre), hi = hi.cwiseMax(level.centre);
    for (std::size_t i = 0; i < x.size(); ++i) all[i] = all[i] || one[i];
  }
  const std::string over = "over-exposed spot: ";
  const std::string act = "; reduce the exposure or the laser power";
  if (surrounding < 2 && core_px.pixels <= kSmallCorePx) return {centroid, ""};
  if (surrounding < 2)
    return {std::nullopt, over + "its ring is too thin, broken or lopsided to centre it (" +
                              std::to_string(surrounding) + " of " + std::to_string(kLevels.size()) +
                              " levels make a circle around the core)" + act};
  const Circles joint = fit_circles(x, all);
  // The ring's centre against the clipped core's own centroid (not the
  // window's centroid, which a halo around the core pulls along with it).
  const double spread = (hi - lo).norm();
  const double core = (centroid + joint.centre - core_px.centroid).norm();
  if (!joint.ok) return {std::nullopt, over + "its ring gives no centre" + act};
  if (spread > kLevelsAgreePx)
    return {std::nullopt, over + "the levels of its ring disagree on the centre by " + fmt(spread) + " px (at most " +
                              fmt(kLevelsAgreePx) + ")" + act};
  if (core > kCoreAgreesPx)
    return {std::nullopt, over + "its clipped core and its ring disagree on the centre by " + fmt(core) + " px (at most " +
                              fmt(kCoreAgreesPx) + ")" + act};
  return {centroid + joint.centre, ""};
}

}  // namespace pointcal::vision::detail
