#include "pointcal/datasets/dataset.hpp"

#include <cmath>
#include <map>
#include <set>
#include <string>

#include "pointcal/datasets/atomic_file.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/yaml_node.hpp"

namespace pointcal::datasets {
namespace {

constexpr const char* kFormat = "pointcal-dataset";
constexpr int kVersion = 1;

std::filesystem::path dataset_file(const std::filesystem::path& dir) { return dir / "dataset.yaml"; }

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items) out += (out.empty() ? "" : ", ") + item;
  return out.empty() ? "none" : out;
}

std::string record_path(std::size_t index, int id) {
  return "records[" + std::to_string(index) + "] (id " + std::to_string(id) + ")";
}

std::string frame_path(std::size_t index) { return "frames[" + std::to_string(index) + "]"; }

// Checks the readings of one pose or frame: one finite value per joint.
void check_joints(const Eigen::VectorXd& joints, int joint_count, const std::string& file, const std::string& path) {
  if (joints.size() != joint_count) {
    throw FileError(file, path,
                    "expected " + std::to_string(joint_count) + " values, got " + std::to_string(joints.size()));
  }
  for (Eigen::Index i = 0; i < joints.size(); ++i) {
    if (!std::isfinite(joints[i])) throw FileError(file, path + "[" + std::to_string(i) + "]", "expected a finite number");
  }
}

void check_image_name(const std::string& image, const std::string& file, const std::string& path) {
  if (image.empty()) throw FileError(file, path, "expected an image path, got an empty string");
  if (std::filesystem::path(image).is_absolute()) {
    throw FileError(file, path, "expected a path relative to the dataset directory, got '" + image + "'");
  }
}

void check_image_exists(const std::filesystem::path& dir, const std::string& image, const std::string& file,
                        const std::string& path) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(dir / image, error)) {
    throw FileError(file, path, "image file '" + image + "' not found in " + dir.string());
  }
}

// A contact record (§5b): its target names a socket, and it has no PSD readings.
void check_contact_record(const ContactSetup& contact, const records::Record& record, const std::string& path,
                          const std::string& file) {
  if (contact.socket_index(record.target) < 0) {
    std::vector<std::string> ids;
    for (const auto& socket : contact.sockets) ids.push_back(socket.id);
    throw FileError(file, path + ".target", "unknown socket '" + record.target + "' (contact.sockets: " + join(ids) + ")");
  }
  if (!record.psd.empty()) {
    throw FileError(file, path + ".psd",
                    "a contact dataset's records carry no PSD readings (a dataset has PSD or contact records, not both)");
  }
}

// Everything a record must satisfy against the dataset's header; `seen_ids`
// maps the ids of the records before it to their index.
void check_record(const Dataset& dataset, const records::Record& record, std::size_t index,
                  const std::map<int, std::size_t>& seen_ids, const std::string& file) {
  const std::string path = record_path(index, record.id);
  if (auto it = seen_ids.find(record.id); it != seen_ids.end()) {
    throw FileError(file, path + ".id", "duplicate record id " + std::to_string(record.id) + " (also " +
                                            record_path(it->second, record.id) + ")");
  }
  if (dataset.contact) {
    check_contact_record(*dataset.contact, record, path, file);
  } else if (dataset.fixture.target_index(record.target) < 0) {
    std::vector<std::string> ids;
    for (const auto& target : dataset.fixture.targets) ids.push_back(target.id);
    throw FileError(file, path + ".target",
                    "unknown target '" + record.target + "' (fixture targets: " + join(ids) + ")");
  }
  check_joints(record.joints, dataset.robot.joint_count(), file, path + ".joints");
  for (const auto& [psd_id, reading] : record.psd) {
    const std::string psd_path = path + ".psd." + psd_id;
    if (dataset.fixture.psd_index(psd_id) < 0) {
      std::vector<std::string> ids;
      for (const auto& psd : dataset.fixture.psds) ids.push_back(psd.id);
      throw FileError(file, psd_path, "unknown PSD id '" + psd_id + "' (fixture PSDs: " + join(ids) + ")");
    }
    for (auto [key, value] : {std::pair{"x", reading.x_mm}, std::pair{"y", reading.y_mm},
                              std::pair{"intensity", reading.intensity}}) {
      if (!std::isfinite(value)) throw FileError(file, psd_path + "." + key, "expected a finite number");
    }
    if (reading.reads < 1)
      throw FileError(file, psd_path + ".reads", "expected a count >= 1 of reads averaged, got " + std::to_string(reading.reads));
  }
  for (std::size_t k = 0; k < record.images.size(); ++k) {
    check_image_name(record.images[k], file, path + ".images[" + std::to_string(k) + "]");
  }
  if (record.alignment) {
    const records::AlignmentLog& log = *record.alignment;
    if (log.moves < 0) throw FileError(file, path + ".alignment.moves", "expected a count >= 0");
    if (!std::isfinite(log.seconds) || log.seconds < 0.0) {
      throw FileError(file, path + ".alignment.seconds", "expected a finite number >= 0");
    }
    for (std::size_t k = 0; k < log.error_mm.size(); ++k) {
      if (!std::isfinite(log.error_mm[k])) {
        throw FileError(file, path + ".alignment.error_mm[" + std::to_string(k) + "]", "expected a finite number");
      }
    }
    if (log.pose_index && *log.pose_index < 0) throw FileError(file, path + ".alignment.pose", "expected an index >= 0");
    for (std::size_t k = 0; k < log.faults.size(); ++k) {
      if (log.faults[k].kind.empty()) {
        throw FileError(file, path + ".alignment.faults[" + std::to_string(k) + "].kind", "expected a fault kind");
      }
    }
  }
}

void check_frame(const Dataset& dataset, const records::CameraFrame& frame, std::size_t index, const std::string& file) {
  check_image_name(frame.image, file, frame_path(index) + ".image");
  check_joints(frame.joints, dataset.robot.joint_count(), file, frame_path(index) + ".joints");
}

// --- reading -----------------------------------------------------------------

records::Record parse_record(const YamlNode& node) {
  records::Record record;
  record.id = node["id"].as_int();
  const YamlNode labelled = node.labelled(" (id " + std::to_string(record.id) + ")");
  record.target = labelled["target"].as_string();
  record.joints = labelled["joints"].as_doubles();
  if (auto psd = labelled.optional("psd")) {
    for (const auto& [psd_id, value] : psd->entries()) {
      records::PsdReading reading;
      reading.x_mm = value["x"].as_double();
      reading.y_mm = value["y"].as_double();
      if (auto intensity = value.optional("intensity")) reading.intensity = intensity->as_double();
      if (auto reads = value.optional("reads")) reading.reads = reads->as_int();
      record.psd[psd_id] = reading;
    }
  }
  if (auto images = labelled.optional("images")) {
    for (const YamlNode& image : images->elements()) record.images.push_back(image.as_string());
  }
  if (auto time = labelled.optional("time")) record.time = time->as_string();
  if (auto alignment = labelled.optional("alignment")) {
    records::AlignmentLog log;
    log.moves = (*alignment)["moves"].as_int();
    log.seconds = (*alignment)["seconds"].as_double();
    if (auto errors = alignment->optional("error_mm")) {
      const Eigen::VectorXd e = errors->as_doubles();
      log.error_mm.assign(e.data(), e.data() + e.size());
    }
    if (auto pose = alignment->optional("pose")) log.pose_index = pose->as_int();
    if (auto faults = alignment->optional("faults")) {
      for (const YamlNode& fault : faults->elements())
        log.faults.push_back({fault["kind"].as_string(), fault["message"].as_string()});
    }
    record.alignment = log;
  }
  return record;
}

records::CameraFrame parse_frame(const YamlNode& node) {
  records::CameraFrame frame;
  frame.image = node["image"].as_string();
  frame.joints = node["joints"].as_doubles();
  const YamlNode laser = node["laser"];
  // `on`/`off` are booleans to YAML 1.1 readers and strings to 1.2 ones: take either.
  const std::string text = laser.as_string();
  if (text == "on" || text == "true") {
    frame.laser_on = true;
  } else if (text == "off" || text == "false") {
    frame.laser_on = false;
  } else {
    laser.fail("expected on or off, got '" + text + "'");
  }
  return frame;
}

// --- writing -----------------------------------------------------------------

void emit_record(YAML::Emitter& out, const records::Record& record) {
  out << YAML::BeginMap;
  out << YAML::Key << "id" << YAML::Value << record.id;
  out << YAML::Key << "target" << YAML::Value;
  emit_string(out, record.target);
  out << YAML::Key << "joints" << YAML::Value;
  emit_doubles(out, record.joints);
  out << YAML::Key << "psd" << YAML::Value;
  if (record.psd.empty()) {
    out << YAML::Flow << YAML::BeginMap << YAML::EndMap;
  } else {
    out << YAML::BeginMap;
    for (const auto& [psd_id, reading] : record.psd) {
      out << YAML::Key;
      emit_string(out, psd_id);
      out << YAML::Value << YAML::Flow << YAML::BeginMap;
      out << YAML::Key << "x" << YAML::Value;
      emit_double(out, reading.x_mm);
      out << YAML::Key << "y" << YAML::Value;
      emit_double(out, reading.y_mm);
      out << YAML::Key << "intensity" << YAML::Value;
      emit_double(out, reading.intensity);
      if (reading.reads != 1) out << YAML::Key << "reads" << YAML::Value << reading.reads;
      out << YAML::EndMap;
    }
    out << YAML::EndMap;
  }
  if (!record.images.empty()) {
    out << YAML::Key << "images" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const auto& image : record.images) emit_string(out, image);
    out << YAML::EndSeq;
  }
  if (record.time) {
    out << YAML::Key << "time" << YAML::Value << YAML::DoubleQuoted << *record.time;
  }
  if (record.alignment) {
    out << YAML::Key << "alignment" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "moves" << YAML::Value << record.alignment->moves;
    out << YAML::Key << "seconds" << YAML::Value;
    emit_double(out, record.alignment->seconds);
    out << YAML::Key << "error_mm" << YAML::Value;
    emit_doubles(out, Eigen::Map<const Eigen::VectorXd>(record.alignment->error_mm.data(),
                                                        static_cast<Eigen::Index>(record.alignment->error_mm.size())));
    if (record.alignment->pose_index) out << YAML::Key << "pose" << YAML::Value << *record.alignment->pose_index;
    if (!record.alignment->faults.empty()) {
      out << YAML::Key << "faults" << YAML::Value << YAML::BeginSeq;
      for (const auto& fault : record.alignment->faults) {
        out << YAML::Flow << YAML::BeginMap << YAML::Key << "kind" << YAML::Value;
        emit_string(out, fault.kind);
        out << YAML::Key << "message" << YAML::Value;
        emit_string(out, fault.message);
        out << YAML::EndMap;
      }
      out << YAML::EndSeq;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
}

// §5b: {id, target, joints}, plus time when recorded.
void emit_contact_record(YAML::Emitter& out, const records::Record& record) {
  out << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "id" << YAML::Value << record.id;
  out << YAML::Key << "target" << YAML::Value;
  emit_string(out, record.target);
  out << YAML::Key << "joints" << YAML::Value;
  emit_doubles(out, record.joints);
  if (record.time) out << YAML::Key << "time" << YAML::Value << YAML::DoubleQuoted << *record.time;
  out << YAML::EndMap;
}

void emit_frame(YAML::Emitter& out, const records::CameraFrame& frame) {
  out << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "image" << YAML::Value;
  emit_string(out, frame.image);
  out << YAML::Key << "joints" << YAML::Value;
  emit_doubles(out, frame.joints);
  // Quoted ("on"): YAML 1.1 readers would take a plain on/off for a boolean.
  out << YAML::Key << "laser" << YAML::Value;
  emit_string(out, frame.laser_on ? "on" : "off");
  out << YAML::EndMap;
}

}  // namespace

void validate_dataset(const Dataset& dataset, const std::filesystem::path& file_path) {
  const std::string file = file_path.string();
  try {
    dataset.robot.validate();
  } catch (const std::invalid_argument& e) {
    throw FileError(file, "robot", e.what());
  }
  if (dataset.contact) validate_contact(*dataset.contact, file);
  const double norm = dataset.laser.direction_flange.norm();
  if (!dataset.contact && (!dataset.laser.origin_flange_mm.allFinite() || !(std::abs(norm - 1.0) <= 1e-6))) {
    throw FileError(file, "laser", "expected a finite origin and a unit direction");
  }
  for (std::size_t t = 0; t < dataset.fixture.targets.size(); ++t) {
    const auto& target = dataset.fixture.targets[t];
    if (target.chain.empty()) {
      throw FileError(file, "fixture.targets[" + std::to_string(t) + "].chain", "expected a non-empty list of PSD ids");
    }
    for (std::size_t k = 0; k < target.chain.size(); ++k) {
      if (dataset.fixture.psd_index(target.chain[k]) < 0) {
        throw FileError(file, "fixture.targets[" + std::to_string(t) + "].chain[" + std::to_string(k) + "]",
                        "target '" + target.id + "': unknown PSD id '" + target.chain[k] + "'");
      }
    }
  }
  std::map<int, std::size_t> seen_ids;
  for (std::size_t i = 0; i < dataset.records.size(); ++i) {
    check_record(dataset, dataset.records[i], i, seen_ids, file);
    seen_ids.emplace(dataset.records[i].id, i);
  }
  for (std::size_t i = 0; i < dataset.frames.size(); ++i) check_frame(dataset, dataset.frames[i], i, file);
  if (dataset.T_base_fixture_estimate && !dataset.T_base_fixture_estimate->matrix().allFinite()) {
    throw FileError(file, "T_base_fixture_estimate", "expected a finite transform");
  }
  if (dataset.ground_truth) {
    check_joints(dataset.ground_truth->joint_offsets_rad, dataset.robot.joint_count(), file,
                 "ground_truth.joint_offsets");
    if (!dataset.ground_truth->T_base_fixture.matrix().allFinite()) {
      throw FileError(file, "ground_truth.T_base_fixture", "expected a finite transform");
    }
  }
}

Dataset read_dataset(const std::filesystem::path& dir) {
  const std::filesystem::path file = dataset_file(dir);
  const YamlNode root = YamlNode::load_file(file);
  if (!root.is_map()) root.fail("expected a map with format: pointcal-dataset");
  const YamlNode format = root["format"];
  if (format.as_string() != kFormat) format.fail(std::string("expected ") + kFormat + ", got '" + format.as_string() + "'");
  const YamlNode version = root["version"];
  if (version.as_int() != kVersion) {
    version.fail("unsupported version " + version.as_string() + " (this build reads version 1)");
  }

  Dataset dataset;
  dataset.robot = read_robot(root["robot"]);
  if (auto contact = root.optional("contact")) {
    dataset.contact = read_contact(*contact);  // §5b: no laser, no fixture
  } else {
    dataset.laser = read_laser(root["laser"]);
    if (auto camera = root.optional("camera")) dataset.camera = read_camera(*camera);
    dataset.fixture = read_fixture(root["fixture"]);
  }
  if (auto noise = root.optional("noise")) {
    if (dataset.contact) {  // §5b: {joint_rad, contact_mm}
      records::HardwareNoise joint_noise;
      read_contact_noise(*noise, joint_noise.joint_rad, *dataset.contact);
      dataset.noise = joint_noise;
    } else {
      dataset.noise = read_noise(*noise);
    }
  }
  if (auto records = root.optional("records")) {
    for (const YamlNode& record : records->elements()) dataset.records.push_back(parse_record(record));
  }
  if (auto frames = root.optional("frames")) {
    for (const YamlNode& frame : frames->elements()) dataset.frames.push_back(parse_frame(frame));
  }
  if (auto truth = root.optional("ground_truth")) {
    GroundTruth ground_truth;
    ground_truth.joint_offsets_rad = (*truth)["joint_offsets"].as_doubles();
    ground_truth.T_base_fixture = read_transform((*truth)["T_base_fixture"]);
    dataset.ground_truth = ground_truth;
  }
  if (auto estimate = root.optional("T_base_fixture_estimate")) dataset.T_base_fixture_estimate = read_transform(*estimate);

  validate_dataset(dataset, file);
  for (std::size_t i = 0; i < dataset.records.size(); ++i) {
    const auto& record = dataset.records[i];
    for (std::size_t k = 0; k < record.images.size(); ++k) {
      check_image_exists(dir, record.images[k], file.string(),
                         record_path(i, record.id) + ".images[" + std::to_string(k) + "]");
    }
  }
  for (std::size_t i = 0; i < dataset.frames.size(); ++i) {
    check_image_exists(dir, dataset.frames[i].image, file.string(), frame_path(i) + ".image");
  }
  return dataset;
}

std::string dataset_to_yaml(const Dataset& dataset) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << kFormat;
  out << YAML::Key << "version" << YAML::Value << kVersion;
  out << YAML::Key << "robot" << YAML::Value;
  emit(out, dataset.robot);
  if (dataset.contact) {
    out << YAML::Key << "contact" << YAML::Value;
    emit(out, *dataset.contact);
  } else {
    out << YAML::Key << "laser" << YAML::Value;
    emit(out, dataset.laser);
    if (dataset.camera) {
      out << YAML::Key << "camera" << YAML::Value;
      emit(out, *dataset.camera);
    }
    out << YAML::Key << "fixture" << YAML::Value;
    emit(out, dataset.fixture);
  }
  if (dataset.contact && (dataset.noise || dataset.contact->contact_noise_mm)) {
    out << YAML::Key << "noise" << YAML::Value;
    emit_contact_noise(out, dataset.noise ? std::optional<double>(dataset.noise->joint_rad) : std::nullopt, *dataset.contact);
  } else if (dataset.noise) {
    out << YAML::Key << "noise" << YAML::Value;
    emit(out, *dataset.noise);
  }
  out << YAML::Key << "records" << YAML::Value;
  if (dataset.records.empty()) {
    out << YAML::Flow << YAML::BeginSeq << YAML::EndSeq;
  } else {
    out << YAML::BeginSeq;
    for (const auto& record : dataset.records) {
      if (dataset.contact) {
        emit_contact_record(out, record);
      } else {
        emit_record(out, record);
      }
    }
    out << YAML::EndSeq;
  }
  if (!dataset.frames.empty()) {
    out << YAML::Key << "frames" << YAML::Value << YAML::BeginSeq;
    for (const auto& frame : dataset.frames) emit_frame(out, frame);
    out << YAML::EndSeq;
  }
  if (dataset.ground_truth) {
    out << YAML::Key << "ground_truth" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "joint_offsets" << YAML::Value;
    emit_doubles(out, dataset.ground_truth->joint_offsets_rad);
    out << YAML::Key << "T_base_fixture" << YAML::Value;
    emit(out, dataset.ground_truth->T_base_fixture);
    out << YAML::EndMap;
  }
  if (dataset.T_base_fixture_estimate) {
    out << YAML::Key << "T_base_fixture_estimate" << YAML::Value;
    emit(out, *dataset.T_base_fixture_estimate);
  }
  out << YAML::EndMap;
  if (!out.good()) throw std::logic_error("dataset emitter: " + out.GetLastError());
  return std::string(out.c_str()) + "\n";
}

void write_dataset(const std::filesystem::path& dir, const Dataset& dataset) {
  const std::filesystem::path file = dataset_file(dir);
  validate_dataset(dataset, file);
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) throw FileError(dir.string(), "", "cannot create the dataset directory: " + error.message());
  write_file_atomically(file, dataset_to_yaml(dataset));
}

// --- DatasetWriter -------------------------------------------------------------

DatasetWriter::DatasetWriter(std::filesystem::path dir, Dataset dataset)
    : dir_(std::move(dir)), dataset_(std::move(dataset)) {}

DatasetWriter DatasetWriter::create(const std::filesystem::path& dir, Dataset header, bool overwrite) {
  const std::filesystem::path file = dataset_file(dir);
  std::error_code error;
  if (!overwrite && std::filesystem::exists(file, error)) {
    throw FileError(file.string(), "", "a dataset already exists here (resume it, or ask to overwrite it)");
  }
  write_dataset(dir, header);
  return DatasetWriter(dir, std::move(header));
}

DatasetWriter DatasetWriter::resume(const std::filesystem::path& dir) { return DatasetWriter(dir, read_dataset(dir)); }

void DatasetWriter::write_or_throw() { write_file_atomically(dataset_file(dir_), dataset_to_yaml(dataset_)); }

void DatasetWriter::append(const records::Record& record) {
  const std::string file = dataset_file(dir_).string();
  std::map<int, std::size_t> seen_ids;
  for (std::size_t i = 0; i < dataset_.records.size(); ++i) seen_ids.emplace(dataset_.records[i].id, i);
  const std::size_t index = dataset_.records.size();
  check_record(dataset_, record, index, seen_ids, file);
  for (std::size_t k = 0; k < record.images.size(); ++k) {
    check_image_exists(dir_, record.images[k], file, record_path(index, record.id) + ".images[" + std::to_string(k) + "]");
  }
  dataset_.records.push_back(record);
  try {
    write_or_throw();
  } catch (...) {
    dataset_.records.pop_back();  // memory stays what the disk holds
    throw;
  }
}

void DatasetWriter::append_frame(const records::CameraFrame& frame) {
  const std::string file = dataset_file(dir_).string();
  const std::size_t index = dataset_.frames.size();
  check_frame(dataset_, frame, index, file);
  check_image_exists(dir_, frame.image, file, frame_path(index) + ".image");
  dataset_.frames.push_back(frame);
  try {
    write_or_throw();
  } catch (...) {
    dataset_.frames.pop_back();
    throw;
  }
}

void DatasetWriter::set_ground_truth(const GroundTruth& truth) {
  const std::optional<GroundTruth> previous = dataset_.ground_truth;
  dataset_.ground_truth = truth;
  try {
    validate_dataset(dataset_, dataset_file(dir_));
    write_or_throw();
  } catch (...) {
    dataset_.ground_truth = previous;
    throw;
  }
}

void DatasetWriter::set_fixture_estimate(const Eigen::Isometry3d& T_base_fixture) {
  const std::optional<Eigen::Isometry3d> previous = dataset_.T_base_fixture_estimate;
  dataset_.T_base_fixture_estimate = T_base_fixture;
  try {
    validate_dataset(dataset_, dataset_file(dir_));
    write_or_throw();
  } catch (...) {
    dataset_.T_base_fixture_estimate = previous;
    throw;
  }
}

}  // namespace pointcal::datasets
