// Image files -> the matcher's GrayImage (OpenCV decoding, as the reference demo reads
// images with cv2.IMREAD_GRAYSCALE).
#pragma once

#include <string>

#include "matcher/image_types.h"

namespace cgmatch {

// Throws std::runtime_error naming the file when it is missing or cannot be decoded.
GrayImage LoadGrayImage(const std::string& path);

}  // namespace cgmatch
