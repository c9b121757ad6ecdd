#include "pointcal/drivers/camera_sources.hpp"

#include <algorithm>
#include <cctype>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/vision/image_file.hpp"

namespace pointcal::drivers {
namespace {

// Grey, and exactly the model's size.
cv::Mat to_model_grey(const cv::Mat& frame, const vision::CameraModel& model, const std::string& device,
                      const std::string& what) {
  if (frame.empty()) throw DriverError(DriverErrorKind::protocol, device, what + ": empty frame");
  cv::Mat grey;
  if (frame.channels() == 1) {
    grey = frame;
  } else if (frame.channels() == 3) {
    cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
  } else if (frame.channels() == 4) {
    cv::cvtColor(frame, grey, cv::COLOR_BGRA2GRAY);
  } else {
    throw DriverError(DriverErrorKind::protocol, device, what + ": " + std::to_string(frame.channels()) + " channels");
  }
  if (grey.depth() != CV_8U) {
    // 16-bit sensors: scale to 8 bits by the type's range, not by the frame's content.
    const double scale = grey.depth() == CV_16U ? 1.0 / 257.0 : 1.0;
    grey.convertTo(grey, CV_8U, scale);
  }
  if (grey.cols != model.width_px || grey.rows != model.height_px) {
    throw DriverError(DriverErrorKind::protocol, device,
                      what + " is " + std::to_string(grey.cols) + " x " + std::to_string(grey.rows) +
                          " px, the camera model says " + std::to_string(model.width_px) + " x " +
                          std::to_string(model.height_px));
  }
  return grey.clone();
}

}  // namespace

VideoCamera::VideoCamera(VideoCameraOptions options, vision::CameraModel model)
    : options_(std::move(options)), model_(model), capture_(std::make_unique<cv::VideoCapture>()) {
  bool opened = false;
  if (options_.device_index) {
    name_ = "camera /dev/video" + std::to_string(*options_.device_index);
    opened = capture_->open(*options_.device_index, cv::CAP_V4L2);
  } else {
    name_ = "camera '" + options_.pipeline + "'";
    const bool gstreamer = options_.pipeline.find('!') != std::string::npos;
    opened = capture_->open(options_.pipeline, gstreamer ? cv::CAP_GSTREAMER : cv::CAP_ANY);
  }
  if (!opened || !capture_->isOpened()) {
    throw DriverError(DriverErrorKind::connection, name_, "cannot be opened (device present? pipeline valid?)");
  }
  if (options_.device_index) {
    capture_->set(cv::CAP_PROP_FRAME_WIDTH, model_.width_px);
    capture_->set(cv::CAP_PROP_FRAME_HEIGHT, model_.height_px);
  }
  if (options_.exposure) {
    // V4L2: manual exposure mode first (1 = manual in the V4L2 menu).
    capture_->set(cv::CAP_PROP_AUTO_EXPOSURE, 1);
    if (!capture_->set(cv::CAP_PROP_EXPOSURE, *options_.exposure)) {
      throw DriverError(DriverErrorKind::refused, name_, "the device does not allow setting the exposure");
    }
  }
}

VideoCamera::~VideoCamera() = default;

cv::Mat VideoCamera::grab() {
  for (int i = 0; i < options_.discard_frames; ++i) capture_->grab();
  cv::Mat frame;
  if (!capture_->read(frame) || frame.empty()) {
    throw DriverError(DriverErrorKind::timeout, name_, "no frame (device unplugged or stream ended)");
  }
  return to_model_grey(frame, model_, name_, "the frame");
}

FolderCamera::FolderCamera(std::filesystem::path folder, vision::CameraModel model, bool loop)
    : folder_(std::move(folder)), model_(model), loop_(loop) {
  const std::string name = "image folder " + folder_.string();
  std::error_code ec;
  if (!std::filesystem::is_directory(folder_, ec)) throw DriverError(DriverErrorKind::connection, name, "not a directory");
  for (const auto& entry : std::filesystem::directory_iterator(folder_)) {
    if (!entry.is_regular_file()) continue;
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (ext == ".png" || ext == ".pgm" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" ||
        ext == ".tiff") {
      files_.push_back(entry.path());
    }
  }
  std::sort(files_.begin(), files_.end());
  if (files_.empty()) throw DriverError(DriverErrorKind::connection, name, "holds no image files");
}

cv::Mat FolderCamera::grab() {
  const std::string name = "image folder " + folder_.string();
  if (next_ >= files_.size()) {
    if (!loop_) {
      throw DriverError(DriverErrorKind::timeout, name, "all " + std::to_string(files_.size()) + " images replayed");
    }
    next_ = 0;
  }
  const auto& file = files_[next_++];
  const vision::ImageFile read = vision::read_image_file(file, cv::IMREAD_UNCHANGED);
  if (!read.problem.empty())
    throw DriverError(DriverErrorKind::protocol, name, file.filename().string() + " cannot be read: " + read.problem);
  return to_model_grey(read.image, model_, name, file.filename().string());
}

}  // namespace pointcal::drivers
