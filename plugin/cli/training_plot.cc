#include "plugin/cli/training_plot.h"

#include <deque>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "plugin/cli/curve_plot.h"

namespace cgmatch {

void WriteTrainingPlot(const std::string& log_csv, const std::string& png_path) {
  std::ifstream in(log_csv);
  if (!in) throw std::runtime_error(log_csv + ": cannot open training log");
  std::string line;
  std::getline(in, line);
  if (line.rfind("step,kind,lr,loss,", 0) != 0) throw std::runtime_error(log_csv + ": not a cgmatch training log");
  constexpr size_t kWindow = 100;  // Steps in the training-loss moving average.
  Curve train{"train loss (mean of 100 steps)", {}, {}}, val{"validation loss", {}, {}};
  Curve precision{"val coarse precision", {}, {}}, recall{"val coarse recall", {}, {}};
  std::deque<double> window;
  double window_sum = 0;
  std::map<int, std::vector<double>> val_rows;  // step -> loss, precision, recall sums and count.
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::istringstream fields(line);
    for (std::string x; std::getline(fields, x, ',');) f.push_back(x);
    if (f.size() < 12) continue;  // A row cut short by a kill.
    const int step = std::stoi(f[0]);
    const double loss = std::stod(f[3]);
    if (f[1] == "train") {
      window.push_back(loss);
      window_sum += loss;
      if (window.size() > kWindow) window_sum -= window.front(), window.pop_front();
      if (step % 10 == 0) {
        train.x.push_back(step);
        train.y.push_back(window_sum / static_cast<double>(window.size()));
      }
    } else if (f[1] == "val") {
      auto& v = val_rows[step];
      v.resize(4, 0);
      v[0] += loss, v[1] += std::stod(f[8]), v[2] += std::stod(f[9]), v[3] += 1;
    }
  }
  for (const auto& [step, v] : val_rows) {
    val.x.push_back(step), val.y.push_back(v[0] / v[3]);
    precision.x.push_back(step), precision.y.push_back(v[1] / v[3]);
    recall.x.push_back(step), recall.y.push_back(v[2] / v[3]);
  }
  WriteCurvePlot(png_path, {train, val, precision, recall}, {"training curves: " + log_csv, "step", "loss / share", true});
}

}  // namespace cgmatch
