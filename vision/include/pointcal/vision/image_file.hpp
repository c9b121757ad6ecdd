#pragma once
/// Reading an image file that may be anything: missing, a directory, empty,
/// text named .png, a truncated PNG or JPEG. The answer is the image or one
/// sentence saying why there is none, never a partly decoded image and never
/// a decoder's own message on standard error (the command line owes the
/// user exactly one line).

#include <filesystem>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace pointcal::vision {

struct ImageFile {
  cv::Mat image;        ///< empty when `problem` is set
  std::string problem;  ///< why there is no image, e.g. "truncated PNG (no IEND chunk)"; empty on success
};

/// Reads and decodes `path` with OpenCV's `imread_flags` (8-bit grey by
/// default). A PNG must hold its IEND chunk and a JPEG its EOI marker
/// near the end: OpenCV would otherwise return a partly grey image of a file cut
/// short. Decoder chatter (libpng, libjpeg) is kept off standard error.
ImageFile read_image_file(const std::filesystem::path& path, int imread_flags = cv::IMREAD_GRAYSCALE);

}  // namespace pointcal::vision
