#pragma once
/// Sub-pixel refinement of a tag's four corners on the full-resolution image:
/// each edge of the black square is re-fitted as a straight line through the
/// gradient-weighted edge positions found along its normal, with the search
/// window re-centred on the current line until the corners stop moving, and
/// the corners are the intersections of adjacent lines.
///
/// libapriltag's own refine_edges does one such pass with a window fixed at
/// the decimated quad, so its corners depend on quad_decimate (up to 0.3 px on
/// ViSP's photograph at 2); iterated, the fit forgets where it started.
/// Pixels: (0, 0) at the centre of the top-left pixel (OpenCV's convention).

#include <array>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

namespace pointcal::vision {

struct CornerRefinementOptions {
  double search_px = 2.0;      ///< half-width of the window along each edge's normal
  double gradient_step_px = 1.0;  ///< the gradient is I(t + step) - I(t - step)
  double sample_spacing_px = 1.0;  ///< between the edge positions fitted along each edge
  int max_iterations = 6;
  double tolerance_px = 0.005;  ///< stop when no corner moves more than this
  /// Samples closer than this fraction of the edge to a corner are left out
  /// (the corner's neighbourhood belongs to two edges).
  double corner_clearance = 0.08;
};

/// Refines `corners_px` (a convex quad, any winding) of a dark square on a
/// brighter surround in `grey` (8-bit, one channel). Returns false, leaving
/// the corners as they were, when an edge has too few usable samples (cut
/// by the image border, no contrast) or the refined quad is degenerate;
/// throws std::invalid_argument for an image that is not 8-bit grey.
bool refine_tag_corners(const cv::Mat& grey, std::array<Eigen::Vector2d, 4>& corners_px,
                        const CornerRefinementOptions& options = {});

}  // namespace pointcal::vision
