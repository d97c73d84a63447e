// Images a command writes to a path the user gave (--visualize, plots): encoded in memory in
// the format the path's extension names (PNG when it has none, e.g. a device or "-"), then
// written through db_io's AtomicFile, so a device or a FIFO is written in place and a regular
// file is replaced whole. Errors are one line naming the path.
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace cgmatch {

// `what` names the image in errors ("the visualization", "the plot").
void WriteImageOutput(const std::string& path, const cv::Mat& image, const std::string& what);

}  // namespace cgmatch
