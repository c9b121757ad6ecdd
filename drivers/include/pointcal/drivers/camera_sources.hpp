#pragma once
/// Camera sources behind servo::Camera: a live camera through OpenCV's
/// VideoCapture (a V4L2 device index, a GStreamer pipeline string, or any
/// URL/file pattern VideoCapture opens), and a replay of a folder of images
/// (offline runs and tests). Both deliver CV_8UC1 frames of exactly the
/// model's size; anything else is a DriverError(protocol), never a resize.

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pointcal/servo/devices.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace cv {
class VideoCapture;
}

namespace pointcal::drivers {

struct VideoCameraOptions {
  std::optional<int> device_index;  ///< V4L2 /dev/videoN
  std::string pipeline;             ///< used when no index: a GStreamer pipeline (contains '!') or a URL/pattern
  std::optional<double> exposure;   ///< CAP_PROP_EXPOSURE, in the device's own units; where it allows it
  int discard_frames = 2;           ///< frames dropped per grab, so the frame is taken after the call (buffers)
};

class VideoCamera final : public servo::Camera {
 public:
  /// Opens the device; throws DriverError(connection) when it cannot be
  /// opened, DriverError(refused) when an exposure is asked and the device
  /// refuses it.
  VideoCamera(VideoCameraOptions options, vision::CameraModel model);
  ~VideoCamera() override;
  cv::Mat grab() override;
  const vision::CameraModel& model() const override { return model_; }

 private:
  VideoCameraOptions options_;
  vision::CameraModel model_;
  std::string name_;
  std::unique_ptr<cv::VideoCapture> capture_;
};

/// Replays the image files of a folder (.png .pgm .jpg .jpeg .bmp .tif
/// .tiff) in name order, one per grab().
class FolderCamera final : public servo::Camera {
 public:
  /// Throws DriverError(connection) for a missing folder or one without images.
  FolderCamera(std::filesystem::path folder, vision::CameraModel model, bool loop = false);
  /// The next image as grey; past the last one: DriverError(timeout) unless `loop`.
  cv::Mat grab() override;
  const vision::CameraModel& model() const override { return model_; }
  const std::vector<std::filesystem::path>& files() const { return files_; }

 private:
  std::filesystem::path folder_;
  vision::CameraModel model_;
  bool loop_;
  std::vector<std::filesystem::path> files_;
  std::size_t next_ = 0;
};

}  // namespace pointcal::drivers
