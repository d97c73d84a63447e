// The PNG of a training run's curves from its log.csv: training loss (moving average),
// validation loss, and coarse precision/recall on the validation pairs.
#pragma once

#include <string>

namespace cgmatch {

// Throws naming the file when the log cannot be read or is not a cgmatch training log.
void WriteTrainingPlot(const std::string& log_csv, const std::string& png_path);

}  // namespace cgmatch
