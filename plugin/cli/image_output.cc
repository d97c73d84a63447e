#include "plugin/cli/image_output.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "db_io/atomic_file.h"

namespace cgmatch {

void WriteImageOutput(const std::string& path, const cv::Mat& image, const std::string& what) {
  std::string extension = path == "-" ? "" : std::filesystem::path(path).extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (extension.empty()) extension = ".png";
  if (!cv::haveImageWriter(extension)) {
    throw std::runtime_error(path + ": cannot write " + what + " in the format '" + extension +
                             "' (name the file .png, .jpg, .bmp, .tif or .webp)");
  }
  std::vector<uchar> bytes;
  bool encoded = false;
  try {
    encoded = cv::imencode(extension, image, bytes);
  } catch (const cv::Exception&) {
    encoded = false;
  }
  if (!encoded) throw std::runtime_error(path + ": cannot encode " + what + " as '" + extension + "'");
  WriteOutputFile(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace cgmatch
