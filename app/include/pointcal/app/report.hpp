#pragma once
/// The calibration report: one self-contained HTML page (inline SVG, no
/// scripts, no network, readable printed), a Markdown twin with the same
/// sections and numbers, and the terminal summary. Each section is built
/// once, by one function (app/src/report.cpp), and rendered for all three
/// (report_section.hpp): the opening line, the verdict, the offsets, the
/// joint origin errors (--model full), the fit, the residuals per record and
/// PSD, the alignment of each pose, the held-out validation, the tool-point
/// accuracy, the images, what to hand the robot, and the dataset.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pointcal/datasets/dataset.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/cross_validation.hpp"
#include "pointcal/solver/tool_accuracy.hpp"
#include "pointcal/solver/verdict.hpp"

namespace pointcal::app {

/// What the offline vision pass made of the dataset's frames.
struct VisionSummary {
  std::optional<Eigen::Isometry3d> T_base_fixture;  ///< from the frames, if any gave one
  std::vector<std::string> used;                    ///< image paths that contributed
  std::vector<std::string> rejected;                ///< "path: why"
};

struct ReportInputs {
  std::filesystem::path dataset_dir;
  const datasets::Dataset* dataset = nullptr;          ///< required
  const solver::CalibrationResult* result = nullptr;   ///< required
  const solver::Verdict* verdict = nullptr;            ///< the verdict on the result; the report opens with it
  std::optional<solver::ToolAccuracy> accuracy;
  std::optional<solver::CrossValidation> validation;
  std::optional<VisionSummary> vision;
  std::string generated_at;                            ///< ISO 8601, shown in the header
  /// Where result.yaml is written: the hand-over section names the files and
  /// the `pointcal export` commands for it (empty: the section is left out).
  std::filesystem::path out_dir;
};

/// What to do with an accepted result, one line each: calibrated.urdf where
/// it is written, the `pointcal export` commands (docs/EXPORT.md), and the
/// re-teaching of the frames that absorb what the data cannot determine.
/// Empty for a rejected result or without an out_dir.
std::vector<std::string> handover_lines(const ReportInputs& inputs);

/// The three renderings of one report, its sections built once.
struct RenderedReport {
  std::string html;      ///< report.html
  std::string markdown;  ///< report.md
  std::string terminal;  ///< the summary `calibrate` and `demo` print
};

/// Throws std::invalid_argument without a dataset or a result.
RenderedReport render_report(const ReportInputs& inputs);

}  // namespace pointcal::app
