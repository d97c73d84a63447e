#include "plugin/image_loading.h"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "localization/image_files.h"

namespace cgmatch {

GrayImage LoadGrayImage(const std::string& path) {
  CheckImageFile(path);  // The same verdict as the database commands, before decoding.
  const cv::Mat gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (gray.empty()) throw std::runtime_error(path + ": cannot decode image");
  GrayImage image;
  image.width = gray.cols;
  image.height = gray.rows;
  image.pixels.resize(static_cast<size_t>(gray.cols) * gray.rows);
  for (int y = 0; y < gray.rows; ++y) {
    std::copy(gray.ptr<uint8_t>(y), gray.ptr<uint8_t>(y) + gray.cols, image.pixels.begin() + static_cast<size_t>(y) * gray.cols);
  }
  return image;
}

}  // namespace cgmatch
