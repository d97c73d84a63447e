// Grayscale photos as the generators use them: CV_32F in [0, 1], read with one clear error
// naming the file, and written as 8-bit PNG under a temporary name, then renamed. OpenCV only.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace cgmatch {

std::vector<cv::Mat> ReadGrayPhotos(const std::vector<std::string>& paths);

// Clamps to [0, 1]; `path` must end in .png.
void WriteGrayPng(const cv::Mat& image, const std::string& path);

}  // namespace cgmatch
