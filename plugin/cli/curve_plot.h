// Line plots as PNG (OpenCV drawing; no plotting library on these machines): evaluation
// curves (MMA, pose-error recall) and the training curves of a run's log.csv.
#pragma once

#include <string>
#include <vector>

namespace cgmatch {

struct Curve {
  std::string label;
  std::vector<double> x, y;  // Same length; non-finite points are skipped.
};

struct PlotOptions {
  std::string title, x_label, y_label;
  bool log_y = false;  // Logarithmic y axis (loss curves); non-positive values are skipped.
  int width = 900, height = 560;
};

// Throws std::runtime_error naming the file when it cannot be written.
void WriteCurvePlot(const std::string& path, const std::vector<Curve>& curves, const PlotOptions& options);

}  // namespace cgmatch
