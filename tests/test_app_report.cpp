// The report: self-contained, its numbers those of the result, and, rendered
// in headless Chromium as a person would see it, every figure drawn.
#include <gtest/gtest.h>

#include <map>
#include <sstream>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "aligned_poses.hpp"
#include "pointcal/app/report.hpp"
#include "pointcal/solver/tool_accuracy.hpp"

using namespace pointcal;

namespace {

struct Fixture {
  datasets::Dataset dataset;
  solver::CalibrationResult result;
  solver::ToolAccuracy accuracy;
  solver::CrossValidation validation;
};

Fixture make_fixture() {
  const auto world = test::default_world(21);
  const auto specs = test::random_pose_specs(world.fixture, {8, 8, 6}, 5);
  auto records = test::aligned_records(world, specs, {1e-5, 0.002, 0.0}, 4);
  for (auto& r : records) {  // an alignment log as the servo writes it: error falling per fine step
    records::AlignmentLog log;
    log.moves = 3 + r.id % 4;
    log.seconds = 1.5 * log.moves;
    for (double e = 0.8; e > 0.004; e *= 0.12) log.error_mm.push_back(e);
    r.alignment = log;
  }
  Fixture f;
  f.dataset.robot = world.robot;
  f.dataset.laser = world.laser;
  f.dataset.fixture = world.fixture;
  f.dataset.noise = records::HardwareNoise{1e-5, 0.002};
  f.dataset.records = records;
  f.dataset.ground_truth = datasets::GroundTruth{world.delta_rad, world.T_base_fixture};
  solver::CalibrationProblem problem;
  problem.robot = world.robot;
  problem.laser = world.laser;
  problem.fixture = world.fixture;
  problem.records = records;
  problem.noise = *f.dataset.noise;
  f.result = solver::calibrate(problem);
  f.accuracy = solver::tool_accuracy(world.robot, f.result, world.delta_rad);
  f.validation = solver::cross_validate(problem, {}, 3, f.result.residual_rms_mm);
  return f;
}

const Fixture& fixture() {
  static const Fixture f = make_fixture();
  return f;
}

app::ReportInputs inputs_of(const Fixture& f) {
  app::ReportInputs in;
  in.dataset_dir = "samples/test";
  in.dataset = &f.dataset;
  in.result = &f.result;
  in.accuracy = f.accuracy;
  in.validation = f.validation;
  return in;
}

int count(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1)) ++n;
  return n;
}

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

}  // namespace

TEST(Report, HtmlIsSelfContainedAndEveryChartHasContent) {
  ASSERT_TRUE(fixture().result.converged) << fixture().result.status;
  const std::string html = app::render_report(inputs_of(fixture())).html;
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(count(html, "http://"), count(html, "xmlns=\"http://www.w3.org/2000/svg\""));  // only SVG's namespace
  EXPECT_EQ(count(html, "https://"), 0);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find(" src="), std::string::npos);
  // Each chart is an <svg ...> ... </svg> block holding bars or a line. Found
  // with find, not std::regex: libstdc++'s regex executor recurses once per
  // character matched and overflowed the stack on a chart's body under ASan.
  int charts = 0;
  for (std::size_t open = html.find("<svg"); open != std::string::npos; open = html.find("<svg", open)) {
    const std::size_t body_begin = html.find('>', open);
    ASSERT_NE(body_begin, std::string::npos) << "chart " << charts << ": unterminated <svg tag";
    const std::size_t close = html.find("</svg>", body_begin);
    ASSERT_NE(close, std::string::npos) << "chart " << charts << " is not closed";
    const std::string body = html.substr(body_begin + 1, close - body_begin - 1);
    EXPECT_TRUE(body.find("class=\"bar\"") != std::string::npos || body.find("class=\"line\"") != std::string::npos)
        << "chart " << charts << " is empty";
    ++charts;
    open = close + 6;
  }
  EXPECT_GE(charts, 5);  // residuals, whitened histogram, alignment, validation, tool sigma
}

TEST(Report, NumbersAreTheResultsNumbers) {
  const auto& f = fixture();
  const app::RenderedReport report = app::render_report(inputs_of(f));
  const std::string& html = report.html;
  const std::string& md = report.markdown;
  for (int j = 0; j < 6; ++j) {
    if (!f.result.identifiable[static_cast<std::size_t>(j)]) {
      EXPECT_NE(md.find("| " + std::to_string(j + 1) + " | — |"), std::string::npos) << "joint " << j + 1;
      continue;
    }
    const std::string offset = fmt("%+.4f", f.result.offsets_rad[j] * 1e3);
    const std::string sigma = fmt("%.4f", *f.result.offsets_sigma_rad[static_cast<std::size_t>(j)] * 1e3);
    EXPECT_NE(html.find("<td>" + offset + "</td><td>" + sigma + "</td>"), std::string::npos) << "joint " << j + 1;
    EXPECT_NE(md.find("| " + std::to_string(j + 1) + " | " + offset + " | " + sigma + " |"), std::string::npos);
  }
  EXPECT_FALSE(f.result.identifiable[0]);  // the fixture pose absorbs joint 1
  const std::string rms = fmt("%.3f", f.result.residual_rms_mm * 1e3);
  EXPECT_NE(html.find(rms + " µm"), std::string::npos);
  EXPECT_NE(md.find(rms + " µm"), std::string::npos);
  EXPECT_NE(md.find("uncalibrated vs true"), std::string::npos);
  // The terminal's offsets table: the same numbers, joint 1 with its reason.
  const std::string& summary = report.terminal;
  EXPECT_NE(summary.find("not identifiable: " + f.result.identifiability[0]), std::string::npos) << summary;
  EXPECT_NE(summary.find("chi2/dof " + fmt("%.3f", f.result.reduced_chi2)), std::string::npos) << summary;
  std::istringstream lines(summary);
  std::map<std::string, std::string> row_of;  // the table's rows by their first word, the joint
  for (std::string line; std::getline(lines, line);) {
    std::istringstream words(line);
    std::string first;
    words >> first;
    row_of.emplace(first, line);
  }
  for (int j = 1; j < 6; ++j) {
    if (!f.result.identifiable[static_cast<std::size_t>(j)]) continue;
    const std::string& row = row_of[std::to_string(j + 1)];
    const std::size_t offset = row.find(fmt("%+.4f", f.result.offsets_rad[j] * 1e3));
    const std::size_t sigma = row.find(fmt("%.4f", *f.result.offsets_sigma_rad[static_cast<std::size_t>(j)] * 1e3));
    EXPECT_NE(offset, std::string::npos) << "joint " << j + 1 << "\n" << summary;
    EXPECT_NE(sigma, std::string::npos) << "joint " << j + 1 << "\n" << summary;
    EXPECT_LT(offset, sigma) << "joint " << j + 1 << ": the offset, then its sigma";
  }
}

TEST(Report, RendersInHeadlessChromiumWithEveryFigureDrawn) {
  const char* candidates[] = {"/usr/bin/chromium", "/usr/bin/chromium-browser"};
  std::string chromium;
  for (const char* c : candidates)
    if (std::filesystem::exists(c)) chromium = c;
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (scripts/install-deps.sh installs it)";

  const auto dir = std::filesystem::temp_directory_path() / ("pointcal-report-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir / "profile");
  const auto page = dir / "report.html", shot = dir / "shot.png", dom = dir / "dom.html";
  std::ofstream(page) << app::render_report(inputs_of(fixture())).html;
  const std::string flags = " --headless --no-sandbox --disable-gpu --no-first-run --disable-background-networking"
                            " --disable-component-update --disable-sync --hide-scrollbars --user-data-dir=" +
                            (dir / "profile").string();
  const std::string url = "file://" + page.string();
  ASSERT_EQ(std::system((chromium + flags + " --window-size=1100,4200 --screenshot=" + shot.string() + " " + url +
                         " > " + (dir / "log1.txt").string() + " 2>&1").c_str()), 0);
  ASSERT_EQ(std::system((chromium + flags + " --dump-dom " + url + " > " + dom.string() + " 2> " +
                         (dir / "log2.txt").string()).c_str()), 0);

  // The page loaded: the DOM Chromium built holds the report's heading and every chart.
  std::stringstream dom_text;
  dom_text << std::ifstream(dom).rdbuf();
  const std::string d = dom_text.str();
  EXPECT_NE(d.find("Joint zero-offset calibration"), std::string::npos);
  EXPECT_GE(count(d, "<svg"), 5);

  // The screenshot shows drawn figures: plenty of non-white pixels, and the
  // charts' blue (#1f77b4) where bars and lines were painted.
  const cv::Mat image = cv::imread(shot.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  int ink = 0, blue = 0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);  // BGR
      if (p[0] < 200 || p[1] < 200 || p[2] < 200) ++ink;
      if (std::abs(p[0] - 0xb4) < 30 && std::abs(p[1] - 0x77) < 30 && std::abs(p[2] - 0x1f) < 30) ++blue;
    }
  }
  EXPECT_GT(ink, image.rows * image.cols / 100);
  EXPECT_GT(blue, 2000);
  if (!std::getenv("POINTCAL_KEEP_SCREENSHOT")) std::filesystem::remove_all(dir);
}
