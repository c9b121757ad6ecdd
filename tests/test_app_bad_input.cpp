// Every command of the command line (CONTRACT.md §7, and run, sim-render)
// against every kind of bad input, run as a process: it must exit non-zero
// (not by a signal, not after a timeout) with exactly one line on standard
// error naming what and where, and leave nothing behind (the sandbox holds
// the same files after the run as before it: no result, no report, no
// temporary file).
//
// Each case starts from a shipped file (robot, fixture, scenario, sample
// dataset) and breaks one thing in it, so whatever is not the case's fault
// is valid input.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "command_runner.hpp"

namespace fs = std::filesystem;

namespace {

const fs::path kSource = POINTCAL_SOURCE_DIR;
const fs::path kRobot = kSource / "data/robots/irb120.yaml";
const fs::path kFixture = kSource / "data/fixtures/dual-psd.yaml";
const fs::path kScenario = kSource / "data/scenarios/irb120-dual-psd.yaml";
const fs::path kCell = kSource / "data/cells/tcp-robot.yaml";
const fs::path kRecordsDataset = kSource / "datasets/samples/irb120-dual-psd";
const fs::path kFramesDataset = kSource / "datasets/samples/irb120-dual-psd-frames";
const fs::path kImage = kFramesDataset / "images/f0000.png";  // laser off, tags in view
const std::string kJoints = "0,0,0,0,0,0";

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_text(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary) << text;
}

// One step of a key path "a.b[2].c": a map key or a sequence index.
struct Step {
  std::string key;
  int index = -1;
};

std::vector<Step> parse_path(const std::string& path) {
  std::vector<Step> steps;
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '.') {
      ++i;
    } else if (path[i] == '[') {
      const std::size_t close = path.find(']', i);
      steps.push_back({"", std::stoi(path.substr(i + 1, close - i - 1))});
      i = close + 1;
    } else {
      const std::size_t end = path.find_first_of(".[", i);
      steps.push_back({path.substr(i, end == std::string::npos ? std::string::npos : end - i)});
      i = end == std::string::npos ? path.size() : end;
    }
  }
  return steps;
}

// Sets (or with `value` null, removes) the node at steps[i..] below `node`.
// Recursion hands each child on by value: reassigning one yaml-cpp handle
// while walking would write into the tree.
void set_at(YAML::Node node, const std::vector<Step>& steps, std::size_t i, const YAML::Node* value) {
  const Step& s = steps[i];
  if (i + 1 < steps.size()) {
    if (s.index >= 0)
      set_at(node[s.index], steps, i + 1, value);
    else
      set_at(node[s.key], steps, i + 1, value);
    return;
  }
  if (value == nullptr) {
    if (s.index >= 0)
      node.remove(s.index);
    else
      node.remove(s.key);
  } else if (s.index >= 0) {
    node[s.index] = *value;
  } else {
    node[s.key] = *value;
  }
}

/// The YAML text of `file` with the node at `key_path` replaced by the YAML
/// `value` (or removed when `value` is "<remove>").
std::string edited(const fs::path& file, const std::string& key_path, const std::string& value) {
  YAML::Node root = YAML::LoadFile(file.string());
  if (value == "<remove>") {
    set_at(root, parse_path(key_path), 0, nullptr);
  } else {
    const YAML::Node v = YAML::Load(value);
    set_at(root, parse_path(key_path), 0, &v);
  }
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

/// A file holding one section of a contract file at its top level (--camera FILE).
std::string section_file(const fs::path& file, const std::string& section) {
  YAML::Node out;
  out[section] = YAML::LoadFile(file.string())[section];
  YAML::Emitter e;
  e << out;
  return std::string(e.c_str()) + "\n";
}

// A copy of a sample dataset: dataset.yaml copied (to be edited), images linked.
fs::path copy_dataset(const fs::path& sample, const fs::path& dir) {
  fs::create_directories(dir);
  fs::copy_file(sample / "dataset.yaml", dir / "dataset.yaml");
  if (fs::exists(sample / "images")) {
    fs::create_directories(dir / "images");
    for (const auto& entry : fs::directory_iterator(sample / "images"))
      fs::create_symlink(entry.path(), dir / "images" / entry.path().filename());
  }
  return dir;
}

// The cell file with absolute section paths and drivers pointing nowhere reachable.
std::string cell_text(const std::string& key_path = "", const std::string& value = "") {
  const fs::path tmp = fs::temp_directory_path() / ("pointcal-badinput-cell-" + std::to_string(::getpid()) + ".yaml");
  YAML::Node root = YAML::LoadFile(kCell.string());
  root["robot"] = (kSource / "data/robots/ur5.yaml").string();
  root["fixture"] = kFixture.string();
  root["drivers"]["robot"]["address"] = "127.0.0.1:1";
  root["drivers"]["psd_box"]["address"] = "127.0.0.1:1";
  YAML::Emitter e;
  e << root;
  write_text(tmp, std::string(e.c_str()) + "\n");
  const std::string text = key_path.empty() ? read_text(tmp) : edited(tmp, key_path, value);
  fs::remove(tmp);
  return text;
}

/// What a case runs: the arguments, and fragments the one error line must hold.
struct Invocation {
  std::vector<std::string> args;
  std::vector<std::string> expect;
};

struct BadInputCase {
  std::string name;
  std::function<Invocation(const fs::path& sandbox)> prepare;
};

std::string str(const fs::path& p) { return p.string(); }

// --- the cases ---------------------------------------------------------------

Invocation fk_with_robot(const fs::path& dir, const std::string& text, std::vector<std::string> expect) {
  const fs::path robot = dir / "robot.yaml";
  write_text(robot, text);
  expect.insert(expect.begin(), str(robot));
  return {{"fk", "--robot", str(robot), "--joints", kJoints}, expect};
}

Invocation detect_with(const fs::path& dir, const std::string& camera_text, const std::string& fixture_text,
                       const fs::path& image, std::vector<std::string> expect) {
  write_text(dir / "camera.yaml", camera_text);
  write_text(dir / "fixture.yaml", fixture_text);
  return {{"detect", str(image), "--camera", str(dir / "camera.yaml"), "--fixture", str(dir / "fixture.yaml")}, expect};
}

std::string camera_text() { return section_file(kFramesDataset / "dataset.yaml", "camera"); }

Invocation detect_with_camera(const fs::path& dir, const std::string& key_path, const std::string& value,
                              std::vector<std::string> expect) {
  write_text(dir / "base-camera.yaml", camera_text());
  const std::string text = edited(dir / "base-camera.yaml", key_path, value);
  fs::remove(dir / "base-camera.yaml");
  expect.insert(expect.begin(), str(dir / "camera.yaml"));
  return detect_with(dir, text, read_text(kFixture), kImage, expect);
}

Invocation detect_with_fixture(const fs::path& dir, const std::string& key_path, const std::string& value,
                               std::vector<std::string> expect) {
  expect.insert(expect.begin(), str(dir / "fixture.yaml"));
  return detect_with(dir, camera_text(), edited(kFixture, key_path, value), kImage, expect);
}

Invocation detect_with_image(const fs::path& dir, const std::string& bytes, std::vector<std::string> expect) {
  const fs::path image = dir / "frame.png";
  write_text(image, bytes);
  expect.insert(expect.begin(), str(image));
  return detect_with(dir, camera_text(), read_text(kFixture), image, expect);
}

Invocation calibrate_edited(const fs::path& dir, const fs::path& sample, const std::string& key_path,
                            const std::string& value, std::vector<std::string> expect) {
  const fs::path dataset = copy_dataset(sample, dir / "dataset");
  write_text(dataset / "dataset.yaml", edited(sample / "dataset.yaml", key_path, value));
  expect.insert(expect.begin(), str(dataset / "dataset.yaml"));
  return {{"calibrate", str(dataset), "--out", str(dir / "out"), "--folds", "0"}, expect};
}

Invocation calibrate_with_frame_bytes(const fs::path& dir, const std::string& bytes, std::vector<std::string> expect) {
  const fs::path dataset = copy_dataset(kFramesDataset, dir / "dataset");
  fs::remove(dataset / "images/f0000.png");
  write_text(dataset / "images/f0000.png", bytes);
  expect.insert(expect.begin(), str(dataset / "dataset.yaml"));
  return {{"calibrate", str(dataset), "--out", str(dir / "out"), "--folds", "0"}, expect};
}

// The sample dataset with only the first `keep` records.
Invocation calibrate_with_records(const fs::path& dir, int keep, std::vector<std::string> expect) {
  const fs::path dataset = copy_dataset(kRecordsDataset, dir / "dataset");
  YAML::Node root = YAML::LoadFile(str(kRecordsDataset / "dataset.yaml"));
  YAML::Node records(YAML::NodeType::Sequence);
  for (int i = 0; i < keep; ++i) records.push_back(root["records"][i]);
  root["records"] = records;
  YAML::Emitter e;
  e << root;
  write_text(dataset / "dataset.yaml", std::string(e.c_str()) + "\n");
  expect.insert(expect.begin(), str(dataset / "dataset.yaml"));
  return {{"calibrate", str(dataset), "--out", str(dir / "out"), "--folds", "0"}, expect};
}

Invocation simulate_edited(const fs::path& dir, const std::string& key_path, const std::string& value,
                           std::vector<std::string> expect) {
  const fs::path scenario = dir / "scenario.yaml";
  write_text(scenario, edited(kScenario, key_path, value));
  expect.insert(expect.begin(), str(scenario));
  return {{"simulate", "--scenario", str(scenario), "--out", str(dir / "out")}, expect};
}

Invocation run_with_cell(const fs::path& dir, const std::string& text, std::vector<std::string> expect) {
  const fs::path cell = dir / "cell.yaml";
  write_text(cell, text);
  expect.insert(expect.begin(), str(cell));
  return {{"run", "--cell", str(cell), "--out", str(dir / "out")}, expect};
}

// A regular file in the way of an output directory: not writable, even for root.
fs::path blocked_dir(const fs::path& dir) {
  write_text(dir / "plain-file", "in the way\n");
  return dir / "plain-file" / "out";
}

std::string truncated_png() { return read_text(kImage).substr(0, 3000); }

const std::vector<BadInputCase>& cases() {
  static const std::vector<BadInputCase> all = {
      // --- fk --robot FILE --joints ... -----------------------------------
      {"FkMissingFile",
       [](const fs::path& d) {
         return Invocation{{"fk", "--robot", str(d / "nope.yaml"), "--joints", kJoints}, {str(d / "nope.yaml"), "cannot open"}};
       }},
      {"FkUnreadableFile",  // a directory where a file is expected
       [](const fs::path& d) {
         fs::create_directories(d / "robot.yaml");
         return Invocation{{"fk", "--robot", str(d / "robot.yaml"), "--joints", kJoints}, {str(d / "robot.yaml")}};
       }},
      {"FkMalformedYaml", [](const fs::path& d) { return fk_with_robot(d, "robot: {joints: [\n", {"malformed YAML"}); }},
      {"FkEmptyFile", [](const fs::path& d) { return fk_with_robot(d, "", {"expected a map with key 'robot'"}); }},
      {"FkWrongType",
       [](const fs::path& d) {
         return fk_with_robot(d, edited(kRobot, "robot.joints[2].d", "abc"), {"robot.joints[2].d", "expected a number"});
       }},
      {"FkWrongTypeMultiLineText",
       [](const fs::path& d) {
         return fk_with_robot(d, edited(kRobot, "robot.joints[2].d", "\"two\\nlines\""), {"robot.joints[2].d"});
       }},
      {"FkMapWhereListExpected",
       [](const fs::path& d) {
         return fk_with_robot(d, edited(kRobot, "robot.joints", "{d: 1}"), {"robot.joints", "expected"});
       }},
      {"FkWrongLength",
       [](const fs::path& d) {
         return fk_with_robot(d, edited(kRobot, "robot.T_base_link0.translation", "[0, 0]"),
                              {"robot.T_base_link0.translation", "expected 3 values, got 2"});
       }},
      {"FkNan",
       [](const fs::path& d) {
         return fk_with_robot(d, edited(kRobot, "robot.joints[1].a", ".nan"), {"robot.joints[1].a", "finite"});
       }},
      {"FkInf",
       [](const fs::path& d) {
         return fk_with_robot(d, edited(kRobot, "robot.joints[4].max", "-.inf"), {"robot.joints[4].max", "finite"});
       }},
      {"FkOverflowingNumber",
       [](const fs::path& d) {
         return fk_with_robot(d, edited(kRobot, "robot.joints[0].d", "1e999"), {"robot.joints[0].d"});
       }},
      {"FkNonUnitQuaternion",
       [](const fs::path& d) {
         return fk_with_robot(d, edited(kRobot, "robot.T_linkN_flange.quat_wxyz", "[0, 0, 0, 1.1]"),
                              {"robot.T_linkN_flange.quat_wxyz", "unit quaternion"});
       }},
      {"FkZeroQuaternion",
       [](const fs::path& d) {
         return fk_with_robot(d, edited(kRobot, "robot.T_base_link0.quat_wxyz", "[0, 0, 0, 0]"),
                              {"robot.T_base_link0.quat_wxyz", "unit quaternion"});
       }},
      {"FkJointsInfinite",
       [](const fs::path&) {
         return Invocation{{"fk", "--robot", str(kRobot), "--joints", "0,0,inf,0,0,0"}, {"--joints: value 3"}};
       }},
      {"FkJointsOverflow",
       [](const fs::path&) {
         return Invocation{{"fk", "--robot", str(kRobot), "--joints", "0,0,0,1e999,0,0"}, {"--joints: value 4"}};
       }},

      // --- detect IMAGE --camera FILE --fixture FILE ------------------------
      {"DetectMissingImage",
       [](const fs::path& d) {
         return detect_with(d, camera_text(), read_text(kFixture), d / "none.png", {str(d / "none.png"), "no such file"});
       }},
      {"DetectTextFileNamedPng",
       [](const fs::path& d) { return detect_with_image(d, "this is not an image\n", {"not a readable image"}); }},
      {"DetectTruncatedPng", [](const fs::path& d) { return detect_with_image(d, truncated_png(), {"truncated PNG"}); }},
      {"DetectEmptyImage", [](const fs::path& d) { return detect_with_image(d, "", {"image"}); }},
      {"DetectImageIsDirectory",
       [](const fs::path& d) {
         fs::create_directories(d / "frame.png");
         return detect_with(d, camera_text(), read_text(kFixture), d / "frame.png", {str(d / "frame.png")});
       }},
      {"DetectCameraSizeMismatch",
       [](const fs::path& d) {
         return detect_with_camera(d, "camera.width", "640", {str(kImage), "1280 x 1024", "640 x 1024"});
       }},
      {"DetectLaserOffNotAnImage",
       [](const fs::path& d) {
         Invocation inv = detect_with(d, camera_text(), read_text(kFixture), kImage, {"--laser-off", str(d / "off.png")});
         write_text(d / "off.png", "text\n");
         inv.args.insert(inv.args.end(), {"--laser-off", str(d / "off.png")});
         return inv;
       }},
      {"DetectMissingCameraFile",
       [](const fs::path& d) {
         Invocation inv = detect_with(d, camera_text(), read_text(kFixture), kImage, {str(d / "cam.yaml"), "cannot open"});
         inv.args[3] = str(d / "cam.yaml");
         return inv;
       }},
      {"DetectCameraMalformedYaml",
       [](const fs::path& d) {
         return detect_with(d, "camera: {width: 1280, height: [", read_text(kFixture), kImage,
                            {str(d / "camera.yaml"), "malformed YAML"});
       }},
      {"DetectCameraMissingKey",
       [](const fs::path& d) { return detect_with_camera(d, "camera.fx", "<remove>", {"camera.fx", "missing required key"}); }},
      {"DetectCameraWrongType",
       [](const fs::path& d) { return detect_with_camera(d, "camera.height", "1024.5", {"camera.height", "integer"}); }},
      {"DetectCameraWrongLength",
       [](const fs::path& d) {
         return detect_with_camera(d, "camera.distortion", "[0, 0, 0, 0]", {"camera.distortion", "expected 5 values, got 4"});
       }},
      {"DetectCameraNan",
       [](const fs::path& d) { return detect_with_camera(d, "camera.cx", ".nan", {"camera.cx", "finite"}); }},
      {"DetectCameraNonUnitQuaternion",
       [](const fs::path& d) {
         return detect_with_camera(d, "camera.T_flange_camera.quat_wxyz", "[0.98, -0.2, 0, 0]",
                                   {"camera.T_flange_camera.quat_wxyz", "unit quaternion"});
       }},
      {"DetectFixtureUnknownPsdInChain",
       [](const fs::path& d) {
         return detect_with_fixture(d, "fixture.targets[0].chain", "[PSD1, PSD9]",
                                    {"fixture.targets[0].chain[1]", "unknown PSD id 'PSD9'"});
       }},
      {"DetectFixtureDuplicateTagId",
       [](const fs::path& d) { return detect_with_fixture(d, "fixture.tags[2].id", "1", {"fixture.tags[2].id", "duplicate"}); }},
      {"DetectFixtureInfiniteTagSize",
       [](const fs::path& d) { return detect_with_fixture(d, "fixture.tags[0].size", ".inf", {"fixture.tags[0].size"}); }},
      {"DetectFixtureNonUnitQuaternion",
       [](const fs::path& d) {
         return detect_with_fixture(d, "fixture.tags[1].T_fixture_tag.quat_wxyz", "[0.5, 0, 0, 0]",
                                    {"fixture.tags[1].T_fixture_tag.quat_wxyz", "unit quaternion"});
       }},

      // --- calibrate DATASET_DIR --out DIR -----------------------------------
      {"CalibrateMissingDataset",
       [](const fs::path& d) {
         return Invocation{{"calibrate", str(d / "none"), "--out", str(d / "out")},
                           {str(d / "none" / "dataset.yaml"), "cannot open"}};
       }},
      {"CalibrateMalformedYaml",
       [](const fs::path& d) {
         const fs::path dataset = copy_dataset(kRecordsDataset, d / "dataset");
         write_text(dataset / "dataset.yaml", read_text(kRecordsDataset / "dataset.yaml") + "records: [{id: 0\n");
         return Invocation{{"calibrate", str(dataset), "--out", str(d / "out")},
                           {str(dataset / "dataset.yaml"), "malformed YAML"}};
       }},
      {"CalibrateWrongFormat",
       [](const fs::path& d) {
         return calibrate_edited(d, kRecordsDataset, "format", "pointcal-result", {"format", "pointcal-dataset"});
       }},
      {"CalibrateUnsupportedVersion",
       [](const fs::path& d) { return calibrate_edited(d, kRecordsDataset, "version", "2", {"version", "unsupported"}); }},
      {"CalibrateWrongType",
       [](const fs::path& d) {
         return calibrate_edited(d, kRecordsDataset, "records[3].joints", "{q1: 0}", {"records[3] (id ", ").joints"});
       }},
      {"CalibrateWrongLength",
       [](const fs::path& d) {
         return calibrate_edited(d, kRecordsDataset, "records[2].joints", "[0, 0, 0, 0, 0]",
                                 {"records[2] (id ", ").joints", "expected 6 values, got 5"});
       }},
      {"CalibrateNanReading",
       [](const fs::path& d) {
         return calibrate_edited(d, kRecordsDataset, "records[1].psd.PSD1.x", ".nan",
                                 {"records[1] (id ", ").psd.PSD1.x", "finite"});
       }},
      {"CalibrateOverflowingJoint",
       [](const fs::path& d) {
         return calibrate_edited(d, kRecordsDataset, "records[0].joints[2]", "1e999", {"records[0] (id ", ").joints[2]"});
       }},
      {"CalibrateInfiniteNoise",
       [](const fs::path& d) { return calibrate_edited(d, kRecordsDataset, "noise.psd_mm", ".inf", {"noise.psd_mm", "finite"}); }},
      {"CalibrateZeroNoise",
       [](const fs::path& d) { return calibrate_edited(d, kRecordsDataset, "noise.psd_mm", "0", {"noise.psd_mm"}); }},
      {"CalibrateNonUnitQuaternion",
       [](const fs::path& d) {
         return calibrate_edited(d, kRecordsDataset, "fixture.psds[0].T_fixture_psd.quat_wxyz", "[1, 0, 0.1, 0]",
                                 {"fixture.psds[0].T_fixture_psd.quat_wxyz", "unit quaternion"});
       }},
      {"CalibrateNonUnitLaserDirection",
       [](const fs::path& d) {
         return calibrate_edited(d, kRecordsDataset, "laser.direction", "[0, 0, 2]", {"laser.direction", "unit vector"});
       }},
      {"CalibrateUnknownTarget",
       [](const fs::path& d) {
         return calibrate_edited(d, kRecordsDataset, "records[4].target", "Z", {"records[4] (id ", ").target", "unknown target 'Z'"});
       }},
      {"CalibrateUnknownPsd",
       [](const fs::path& d) {
         return calibrate_edited(d, kRecordsDataset, "records[0].psd.PSD7", "{x: 0, y: 0}",
                                 {"records[0] (id ", ").psd.PSD7", "unknown PSD id 'PSD7'"});
       }},
      {"CalibrateDuplicateRecordId",
       [](const fs::path& d) {
         const int id = YAML::LoadFile(str(kRecordsDataset / "dataset.yaml"))["records"][0]["id"].as<int>();
         return calibrate_edited(d, kRecordsDataset, "records[1].id", std::to_string(id), {"records[1]", "duplicate record id"});
       }},
      {"CalibrateGroundTruthWrongLength",
       [](const fs::path& d) {
         return calibrate_edited(d, kRecordsDataset, "ground_truth.joint_offsets", "[0, 0]",
                                 {"ground_truth.joint_offsets", "expected 6 values, got 2"});
       }},
      {"CalibrateNoRecords", [](const fs::path& d) { return calibrate_with_records(d, 0, {"records", "no records"}); }},
      {"CalibrateTooFewRecords", [](const fs::path& d) { return calibrate_with_records(d, 2, {"records", "2 records"}); }},
      {"CalibrateMissingFrameImage",
       [](const fs::path& d) {
         return calibrate_edited(d, kFramesDataset, "frames[0].image", "images/none.png", {"frames[0].image", "not found"});
       }},
      {"CalibrateMissingRecordImage",
       [](const fs::path& d) {
         return calibrate_edited(d, kFramesDataset, "records[0].images", "[images/none.png]",
                                 {"records[0] (id ", ").images[0]", "not found"});
       }},
      {"CalibrateFrameTextFileNamedPng",
       [](const fs::path& d) {
         return calibrate_with_frame_bytes(d, "not an image\n", {"frames[0].image", "not a readable image"});
       }},
      {"CalibrateFrameTruncatedPng",
       [](const fs::path& d) { return calibrate_with_frame_bytes(d, truncated_png(), {"frames[0].image", "truncated PNG"}); }},
      {"CalibrateFrameEmptyImage",
       [](const fs::path& d) { return calibrate_with_frame_bytes(d, "", {"frames[0].image", "empty file"}); }},
      {"CalibrateCameraSizeMismatch",
       [](const fs::path& d) {
         return calibrate_edited(d, kFramesDataset, "camera.height", "1000", {"frames[0].image", "1280 x 1024", "1280 x 1000"});
       }},
      {"CalibrateOutputNotWritable",
       [](const fs::path& d) {
         const fs::path dataset = copy_dataset(kRecordsDataset, d / "dataset");
         const fs::path out = blocked_dir(d);
         return Invocation{{"calibrate", str(dataset), "--out", str(out), "--folds", "0"}, {str(out)}};
       }},
      {"CalibrateBadMethod",
       [](const fs::path& d) {
         const fs::path dataset = copy_dataset(kRecordsDataset, d / "dataset");
         return Invocation{{"calibrate", str(dataset), "--method", "best"}, {"--method", "best"}};
       }},
      {"CalibrateNonNumberOption",
       [](const fs::path& d) {
         const fs::path dataset = copy_dataset(kRecordsDataset, d / "dataset");
         return Invocation{{"calibrate", str(dataset), "--psd-noise", "nan"}, {"--psd-noise"}};
       }},

      // --- simulate --scenario FILE --out DIR --------------------------------
      {"SimulateMissingScenario",
       [](const fs::path& d) {
         return Invocation{{"simulate", "--scenario", str(d / "none.yaml"), "--out", str(d / "out")}, {str(d / "none.yaml")}};
       }},
      {"SimulateMalformedYaml",
       [](const fs::path& d) {
         write_text(d / "scenario.yaml", "format: pointcal-scenario\nversion: 1\nrobot: [\n");
         return Invocation{{"simulate", "--scenario", str(d / "scenario.yaml"), "--out", str(d / "out")},
                           {str(d / "scenario.yaml"), "malformed YAML"}};
       }},
      {"SimulateWrongType",
       [](const fs::path& d) { return simulate_edited(d, "truth.joint_offsets", "zero", {"truth.joint_offsets"}); }},
      {"SimulateWrongLength",
       [](const fs::path& d) {
         return simulate_edited(d, "truth.joint_offsets", "[0, 0, 0, 0, 0]", {"truth.joint_offsets", "expected 6 values, got 5"});
       }},
      {"SimulateViewJointsWrongLength",
       [](const fs::path& d) {
         return simulate_edited(d, "session.view_joints[0]", "[0, 0, 0]", {"session.view_joints[0]", "expected 6 values, got 3"});
       }},
      {"SimulateNan",
       [](const fs::path& d) { return simulate_edited(d, "noise.joint_rad", ".nan", {"noise.joint_rad", "finite"}); }},
      {"SimulateOverflowingNumber",
       [](const fs::path& d) {
         return simulate_edited(d, "truth.T_base_fixture.translation", "[390, 1e999, 60]", {"truth.T_base_fixture.translation[1]"});
       }},
      {"SimulateNonUnitQuaternion",
       [](const fs::path& d) {
         return simulate_edited(d, "truth.T_base_fixture.quat_wxyz", "[0.99, 0, 0, 0.12]",
                                {"truth.T_base_fixture.quat_wxyz", "unit quaternion"});
       }},
      {"SimulateUnknownTarget",
       [](const fs::path& d) {
         return simulate_edited(d, "session.poses_per_target", "{A: 2, Q: 3}", {"session.poses_per_target.Q", "'Q'"});
       }},
      {"SimulateUnknownTruthPsd",
       [](const fs::path& d) {
         return simulate_edited(d, "truth.psds",
                                "[{id: PSD5, T_fixture_psd: {translation: [0, 0, 0], quat_wxyz: [1, 0, 0, 0]}}]",
                                {"truth.psds[0].id", "'PSD5'"});
       }},
      {"SimulateUnknownTagFamily",
       [](const fs::path& d) { return simulate_edited(d, "fixture.tags[0].family", "tag25h9", {"fixture.tags[0].family"}); }},
      {"SimulateFixtureWithoutTags",
       [](const fs::path& d) { return simulate_edited(d, "fixture.tags", "<remove>", {"fixture.tags", "at least one tag"}); }},
      {"SimulateNoPoses",
       [](const fs::path& d) {
         return simulate_edited(d, "session.poses_per_target", "{A: 0, B: 0, P: 0}",
                                {"session.poses_per_target", "at least one pose"});
       }},
      {"SimulateFineToleranceNotPositive",
       [](const fs::path& d) {
         return simulate_edited(d, "session.fine_tolerance_mm", "0", {"session.fine_tolerance_mm", "> 0"});
       }},
      {"SimulateOutputNotWritable",
       [](const fs::path& d) {
         const fs::path out = blocked_dir(d);
         return Invocation{{"simulate", "--scenario", str(kScenario), "--out", str(out)}, {str(out)}};
       }},
      {"SimulateBadSeed",
       [](const fs::path& d) {
         return Invocation{{"simulate", "--scenario", str(kScenario), "--out", str(d / "out"), "--seed", "-3"}, {"--seed"}};
       }},

      // --- sim-render --scenario FILE --joints ... --out FILE ------------------
      {"SimRenderMissingScenario",
       [](const fs::path& d) {
         return Invocation{{"sim-render", "--scenario", str(d / "none.yaml"), "--joints", kJoints, "--out", str(d / "x.png")},
                           {str(d / "none.yaml")}};
       }},
      {"SimRenderNonUnitQuaternion",
       [](const fs::path& d) {
         write_text(d / "scenario.yaml", edited(kScenario, "camera.T_flange_camera.quat_wxyz", "[1, 1, 0, 0]"));
         return Invocation{{"sim-render", "--scenario", str(d / "scenario.yaml"), "--joints", kJoints, "--out", str(d / "x.png")},
                           {str(d / "scenario.yaml"), "camera.T_flange_camera.quat_wxyz"}};
       }},
      {"SimRenderJointsNan",
       [](const fs::path& d) {
         return Invocation{{"sim-render", "--scenario", str(kScenario), "--joints", "0,0,nan,0,0,0", "--out", str(d / "x.png")},
                           {"--joints", "nan"}};
       }},
      {"SimRenderJointsWrongLength",
       [](const fs::path& d) {
         return Invocation{{"sim-render", "--scenario", str(kScenario), "--joints", "0,0,0", "--out", str(d / "x.png")},
                           {"--joints", "3"}};
       }},
      {"SimRenderJointsEmpty",
       [](const fs::path& d) {
         return Invocation{{"sim-render", "--scenario", str(kScenario), "--joints", "", "--out", str(d / "x.png")},
                           {"--joints"}};
       }},
      {"SimRenderOutputNotWritable",
       [](const fs::path& d) {
         const fs::path out = blocked_dir(d) / "x.png";
         return Invocation{{"sim-render", "--scenario", str(kScenario), "--joints", "0,0,0.3,0,1.2,0", "--out", str(out)},
                           {str(out)}};
       }},

      // --- demo --out DIR -----------------------------------------------------
      {"DemoOutputNotWritable",
       [](const fs::path& d) {
         const fs::path out = blocked_dir(d);
         return Invocation{{"demo", "--out", str(out)}, {str(out)}};
       }},

      // --- run --cell FILE --out DIR -------------------------------------------
      {"RunMissingCell",
       [](const fs::path& d) {
         return Invocation{{"run", "--cell", str(d / "none.yaml"), "--out", str(d / "out")}, {str(d / "none.yaml"), "cannot open"}};
       }},
      {"RunMalformedCell", [](const fs::path& d) { return run_with_cell(d, "format: pointcal-cell\ndrivers: {\n", {"malformed YAML"}); }},
      {"RunCellWrongType",
       [](const fs::path& d) {
         return run_with_cell(d, cell_text("drivers.robot.timeout_s", "soon"), {"drivers.robot.timeout_s", "expected a number"});
       }},
      {"RunCellNan",
       [](const fs::path& d) {
         return run_with_cell(d, cell_text("camera.fx", ".nan"), {"camera.fx", "finite"});
       }},
      {"RunCellViewJointsWrongLength",
       [](const fs::path& d) {
         return run_with_cell(d, cell_text("session.view_joints[0]", "[0, 1]"), {"session.view_joints[0]", "expected 6 values, got 2"});
       }},
      {"RunCellUnknownTarget",
       [](const fs::path& d) {
         return run_with_cell(d, cell_text("session.poses_per_target", "{A: 2, Q: 3}"), {"session.poses_per_target.Q", "'Q'"});
       }},
      {"RunCellMissingSectionFile",
       [](const fs::path& d) {
         return run_with_cell(d, cell_text("robot", str(d / "no-robot.yaml")), {": robot: ", str(d / "no-robot.yaml"), "cannot open"});
       }},
      {"RunCellNonUnitQuaternion",
       [](const fs::path& d) {
         return run_with_cell(d, cell_text("camera.T_flange_camera.quat_wxyz", "[2, 0, 0, 0]"),
                              {"camera.T_flange_camera.quat_wxyz", "unit quaternion"});
       }},

      // --- the command line itself ---------------------------------------------
      {"UnknownCommand", [](const fs::path&) { return Invocation{{"frobnicate"}, {"frobnicate"}}; }},
      {"NoCommand", [](const fs::path&) { return Invocation{{}, {"subcommand"}}; }},
      {"MissingRequiredOption", [](const fs::path&) { return Invocation{{"fk", "--joints", kJoints}, {"--robot"}}; }},
      {"UnknownOption",
       [](const fs::path&) { return Invocation{{"fk", "--robot", str(kRobot), "--joints", kJoints, "--jionts"}, {"--jionts"}}; }},
  };
  return all;
}

// Every file below `dir` (relative, with its size), symlinks not followed.
std::set<std::string> listing(const fs::path& dir) {
  std::set<std::string> files;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it) {
    std::string entry = fs::relative(it->path(), dir).string();
    if (it->is_regular_file() && !it->is_symlink()) entry += " " + std::to_string(it->file_size());
    files.insert(entry);
  }
  return files;
}

class BadInput : public ::testing::TestWithParam<BadInputCase> {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(pointcal::test::pointcal_binary()))
        << pointcal::test::pointcal_binary() << " not built (cmake --build <dir> --target pointcal)";
    sandbox_ = fs::temp_directory_path() / ("pointcal-badinput-" + std::to_string(::getpid()) + "-" + GetParam().name);
    fs::remove_all(sandbox_);
    fs::create_directories(sandbox_);
  }
  void TearDown() override { fs::remove_all(sandbox_); }
  fs::path sandbox_;
};

TEST_P(BadInput, ExitsNonZeroWithOneLineNamingWhatAndWhereAndWritesNothing) {
  const Invocation inv = GetParam().prepare(sandbox_);
  const std::set<std::string> before = listing(sandbox_);
  const pointcal::test::CommandOutcome r = pointcal::test::run_pointcal(inv.args, 60.0);
  std::string command = "pointcal";
  for (const auto& a : inv.args) command += " '" + a + "'";
  SCOPED_TRACE(command);
  if (std::getenv("POINTCAL_SHOW_ERRORS")) std::printf("%s\n  -> %s", command.c_str(), r.err.c_str());

  ASSERT_FALSE(r.timed_out) << "hung";
  ASSERT_TRUE(r.exited) << "killed by signal " << r.signal << "; stderr:\n" << r.err;
  EXPECT_NE(r.status, 0) << r.out;
  EXPECT_EQ(r.error_lines(), 1) << r.err;
  EXPECT_TRUE(!r.err.empty() && r.err.back() == '\n') << r.err;
  for (const std::string& fragment : inv.expect) EXPECT_NE(r.err.find(fragment), std::string::npos) << fragment << " in: " << r.err;
  // Nothing was created, changed or left behind (no result, report, dataset or temporary file).
  EXPECT_EQ(listing(sandbox_), before);
}

INSTANTIATE_TEST_SUITE_P(EveryCommand, BadInput, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<BadInputCase>& info) { return info.param.name; });

}  // namespace
