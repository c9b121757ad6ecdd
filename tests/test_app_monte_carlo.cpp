// pointcal montecarlo, the command: bad arguments give one line and write
// nothing (the runs themselves: test_validation_monte_carlo.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>


namespace fs = std::filesystem;

namespace {

const std::string kBinary = POINTCAL_BINARY_DIR "/app/pointcal";
const std::string kScenario = POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml";

std::string text_of(const fs::path& path) {
  std::stringstream s;
  s << std::ifstream(path).rdbuf();
  return s.str();
}

int count_lines(const std::string& text) {
  int lines = 0;
  for (char c : text) lines += c == '\n';
  return lines;
}

}  // namespace

TEST(MonteCarloCommand, BadArgumentsGiveOneLine) {
  const fs::path out = fs::temp_directory_path() / ("pointcal-mc-" + std::to_string(::getpid()));
  const fs::path log = out.string() + ".log";
  for (const std::string& args : {"--trials 0", "--trials 2 --jobs 0"}) {
    const int status = std::system((kBinary + " montecarlo --scenario " + kScenario + " --out " + out.string() + " " +
                                    args + " > " + log.string() + " 2>&1").c_str());
    EXPECT_NE(status, 0) << args;
    const std::string text = text_of(log);
    EXPECT_EQ(count_lines(text), 1) << text;
    EXPECT_NE(text.find(args.find("jobs") != std::string::npos ? "--jobs" : "--trials"), std::string::npos) << text;
  }
  const fs::path bad = out.string() + "-scenario.yaml";
  std::ofstream(bad) << text_of(kScenario) << "montecarlo: {offset_range_rad: -0.001}\n";
  const int status = std::system((kBinary + " montecarlo --scenario " + bad.string() + " --out " + out.string() +
                                  " --trials 1 > " + log.string() + " 2>&1").c_str());
  EXPECT_NE(status, 0);
  const std::string text = text_of(log);
  EXPECT_EQ(count_lines(text), 1) << text;
  EXPECT_NE(text.find("montecarlo.offset_range_rad"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(out / "montecarlo.yaml")) << "nothing written on bad input";
  fs::remove_all(out);
  fs::remove(log);
  fs::remove(bad);
}
