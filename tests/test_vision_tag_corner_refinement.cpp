// Corner refinement against exact geometry: a dark quadrilateral with known
// sub-pixel corners, rendered by area coverage (16 x 16 sub-pixel samples), then
// blurred and given sensor noise; the refined corners are compared with the
// drawn ones, from starts up to 1.5 px off.
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pointcal/vision/tag_corner_refinement.hpp"

namespace {

using namespace pointcal;
using Corners = std::array<Eigen::Vector2d, 4>;

/// A dark (40) quad on a bright (210) surround; pixel (i, j) covers
/// [i - 0.5, i + 0.5] x [j - 0.5, j + 0.5] (OpenCV's convention) and its grey
/// is the area fraction of the quad in it, from 16 x 16 sub-pixel centres.
cv::Mat render_quad(const Corners& corners, cv::Size size, double blur_sigma_px, double noise_grey, unsigned seed) {
  const int s = 16;
  // Inside a convex quad of either winding: the same side of all four edges.
  const auto inside = [&](double x, double y) {
    int positive = 0, negative = 0;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d& a = corners[k];
      const Eigen::Vector2d& b = corners[(k + 1) % 4];
      const double cross = (b.x() - a.x()) * (y - a.y()) - (b.y() - a.y()) * (x - a.x());
      (cross > 0 ? positive : negative)++;
    }
    return positive == 4 || negative == 4;
  };
  cv::Mat image(size, CV_32F);
  for (int r = 0; r < size.height; ++r)
    for (int c = 0; c < size.width; ++c) {
      int dark = 0;
      for (int i = 0; i < s; ++i)
        for (int j = 0; j < s; ++j) dark += inside(c - 0.5 + (j + 0.5) / s, r - 0.5 + (i + 0.5) / s);
      const double fraction = static_cast<double>(dark) / (s * s);
      image.at<float>(r, c) = static_cast<float>(210.0 - 170.0 * fraction);
    }
  if (blur_sigma_px > 0) cv::GaussianBlur(image, image, cv::Size(0, 0), blur_sigma_px);
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, static_cast<float>(noise_grey));
  for (int r = 0; r < image.rows; ++r)
    for (int c = 0; c < image.cols; ++c) image.at<float>(r, c) += noise(rng);
  cv::Mat out;
  image.convertTo(out, CV_8U);  // rounds and saturates
  return out;
}

const Corners kTruth = {Eigen::Vector2d(52.3, 141.7), Eigen::Vector2d(148.6, 150.2), Eigen::Vector2d(139.1, 57.45),
                        Eigen::Vector2d(61.8, 48.9)};

double worst_error(const Corners& a, const Corners& b) {
  double worst = 0;
  for (int k = 0; k < 4; ++k) worst = std::max(worst, (a[k] - b[k]).norm());
  return worst;
}

TEST(TagCornerRefinement, RecoversDrawnCornersFromStartsOneAndAHalfPixelsOff) {
  const cv::Mat image = render_quad(kTruth, {200, 200}, 0.8, 2.0, 1);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> offset(-1.06, 1.06);  // up to 1.5 px off
  for (int trial = 0; trial < 5; ++trial) {
    Corners start = kTruth;
    for (auto& c : start) c += Eigen::Vector2d(offset(rng), offset(rng));
    Corners refined = start;
    ASSERT_TRUE(vision::refine_tag_corners(image, refined)) << trial;
    EXPECT_LT(worst_error(refined, kTruth), 0.05) << "trial " << trial << ", start " << worst_error(start, kTruth)
                                                  << " px off";
  }
}

TEST(TagCornerRefinement, ResultDoesNotDependOnTheStart) {
  const cv::Mat image = render_quad(kTruth, {200, 200}, 1.0, 3.0, 2);
  Corners a = kTruth, b = kTruth;
  for (int k = 0; k < 4; ++k) {
    a[k] += Eigen::Vector2d(1.0, -0.8);
    b[k] += Eigen::Vector2d(-0.9, 1.1);
  }
  ASSERT_TRUE(vision::refine_tag_corners(image, a));
  ASSERT_TRUE(vision::refine_tag_corners(image, b));
  EXPECT_LT(worst_error(a, b), 0.01);
}

TEST(TagCornerRefinement, WindingOrderDoesNotMatter) {
  const cv::Mat image = render_quad(kTruth, {200, 200}, 0.8, 2.0, 3);
  Corners reversed = {kTruth[3], kTruth[2], kTruth[1], kTruth[0]};
  for (auto& c : reversed) c += Eigen::Vector2d(0.7, 0.6);
  ASSERT_TRUE(vision::refine_tag_corners(image, reversed));
  const Corners back = {reversed[3], reversed[2], reversed[1], reversed[0]};
  EXPECT_LT(worst_error(back, kTruth), 0.05);
}

TEST(TagCornerRefinement, QuadCutByTheImageBorderIsLeftAlone) {
  Corners cut = kTruth;
  for (auto& c : cut) c.x() -= 60.0;  // the left edge is outside the image
  const cv::Mat image = render_quad(cut, {200, 200}, 0.8, 2.0, 4);
  Corners refined = cut;
  EXPECT_FALSE(vision::refine_tag_corners(image, refined));
  EXPECT_EQ(worst_error(refined, cut), 0.0);
}

TEST(TagCornerRefinement, NonGreyImageIsMisuse) {
  Corners c = kTruth;
  EXPECT_THROW(vision::refine_tag_corners(cv::Mat(10, 10, CV_8UC3), c), std::invalid_argument);
  EXPECT_THROW(vision::refine_tag_corners(cv::Mat(), c), std::invalid_argument);
}

}  // namespace
