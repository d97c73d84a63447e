#include "matcher/gray_images.h"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

namespace cgmatch {

std::vector<cv::Mat> ReadGrayPhotos(const std::vector<std::string>& paths) {
  std::vector<cv::Mat> photos;
  for (const std::string& path : paths) {
    const cv::Mat gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (gray.empty()) throw std::runtime_error(path + ": cannot read the photo");
    cv::Mat f;
    gray.convertTo(f, CV_32F, 1.0 / 255);
    photos.push_back(f);
  }
  return photos;
}

void WriteGrayPng(const cv::Mat& image, const std::string& path) {
  cv::Mat bytes;
  cv::Mat(cv::min(cv::max(image, 0.0), 1.0)).convertTo(bytes, CV_8U, 255);
  const std::filesystem::path p(path), tmp = p.parent_path() / (p.stem().string() + ".tmp.png");
  if (!cv::imwrite(tmp.string(), bytes)) throw std::runtime_error(tmp.string() + ": cannot write");
  std::filesystem::rename(tmp, p);
}

}  // namespace cgmatch
