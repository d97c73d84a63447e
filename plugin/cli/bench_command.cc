#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <map>
#include <random>
#include <sstream>

#include "matcher/process_memory.h"
#include "matcher/training/trainer.h"
#include "plugin/cli/commands.h"
#include "plugin/cli/cpu_kernels.h"
#include "plugin/image_loading.h"
#include "plugin/cli/matcher_flags.h"

namespace cgmatch {
namespace {

struct BenchFlags {
  std::string sizes = "640x480,832x832";
  std::string image0, image1;
  int repeats = 3;
  MatcherOptions matcher;
  std::string train_config;
  int pairs_per_step = 0;  // 0: the train config's.
};

GrayImage Noise(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  GrayImage image{w, h, std::vector<uint8_t>(static_cast<size_t>(w) * h)};
  for (auto& p : image.pixels) p = static_cast<uint8_t>(rng() % 256);
  return image;
}

// Real images are resized to the benchmark size (bilinear, as the reference demo).
GrayImage Resized(const GrayImage& image, int w, int h) {
  cv::Mat src(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.pixels.data())), dst;
  cv::resize(src, dst, cv::Size(w, h), 0, 0, cv::INTER_LINEAR);
  GrayImage out{w, h, std::vector<uint8_t>(dst.data, dst.data + static_cast<size_t>(w) * h)};
  return out;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void RunBench(const BenchFlags& flags) {
  MatcherOptions options = ResolveMatcherOptions(flags.matcher);
  options.resize_max = 0;  // Time exactly the requested sizes.
  const Matcher matcher(options);
  std::printf("bench: %s, %d threads, median of %d runs after one warm-up\nkernels: %s\n", matcher.Describe().c_str(),
              TorchThreads(), flags.repeats, Describe(DetectCpuKernels()).c_str());
  std::printf("%-9s %9s %9s %9s %9s %9s %9s %9s %9s %8s %10s\n", "size", "backbone", "confid.", "transf.", "coarse",
              "fpn", "fine", "refine", "total", "matches", "peakRSS");
  std::istringstream list(flags.sizes);
  for (std::string size; std::getline(list, size, ',');) {
    int w = 0, h = 0;
    if (std::sscanf(size.c_str(), "%dx%d", &w, &h) != 2 || w < 32 || h < 32) {
      throw std::invalid_argument("--sizes: '" + size + "' is not WIDTHxHEIGHT");
    }
    const GrayImage a = flags.image0.empty() ? Noise(w, h, 1) : Resized(LoadGrayImage(flags.image0), w, h);
    const GrayImage b = flags.image1.empty() ? Noise(w, h, 2) : Resized(LoadGrayImage(flags.image1), w, h);
    std::map<std::string, std::vector<double>> stages;
    std::map<std::string, double> raises;  // Peak-RSS raise per stage in the warm-up run.
    size_t matches = 0;
    for (int r = 0; r <= flags.repeats; ++r) {
      const auto before = matcher.StageMilliseconds();
      const auto raised_before = matcher.StagePeakRaiseMegabytes();
      matches = matcher.Match(a, b).scores.size();
      if (r == 0) {  // Warm-up: the run in which this size sets its peak.
        for (const auto& [stage, mb] : matcher.StagePeakRaiseMegabytes()) {
          raises[stage] = mb - (raised_before.count(stage) ? raised_before.at(stage) : 0.0);
        }
        continue;
      }
      double total = 0;
      for (const auto& [stage, ms] : matcher.StageMilliseconds()) {
        const double d = ms - (before.count(stage) ? before.at(stage) : 0.0);
        stages[stage].push_back(d);
        total += d;
      }
      stages["total"].push_back(total);
    }
    // Stages that did not run (patch refinement when off) print 0.
    auto median = [&](const std::string& stage) { return stages.count(stage) ? Median(stages.at(stage)) : 0.0; };
    std::printf("%-9s %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %8zu %8.0fMB\n", size.c_str(), median("backbone"),
                median("confidence"), median("transformer"), median("coarse_matching"), median("fpn"), median("fine"),
                median("refinement"), median("total"), matches, PeakRssMegabytes());
    auto raise = [&](const std::string& stage) { return raises.count(stage) ? raises.at(stage) : 0.0; };
    std::printf("%-9s %7.0fMB %7.0fMB %7.0fMB %7.0fMB %7.0fMB %7.0fMB  (peak RSS raised by each stage, warm-up run)\n",
                "", raise("backbone"), raise("confidence"), raise("transformer"), raise("coarse_matching"), raise("fpn"),
                raise("fine"));
  }
}

// Training steps of a config on its own data, by stage (the figure behind the training
// step target of the tiny model).
void RunTrainingBench(const BenchFlags& flags) {
  TrainConfig config = ReadTrainConfig(flags.train_config);
  config.num_threads = TorchThreads();  // --num_threads, or torch's default.
  if (flags.pairs_per_step > 0) config.pairs_per_step = flags.pairs_per_step;
  const int warmup = 2;
  const auto times = TimeTrainingSteps(config, warmup, flags.repeats);
  std::printf("bench: training steps of %s (%s, %s, %dx%d pairs, rendered fraction %.2f), %d pairs per step, %s, "
              "median of %d steps after %d\n",
              flags.train_config.c_str(), config.model.c_str(), ToString(config.attention).c_str(), config.data.width,
              config.data.height, config.rendered_fraction, config.pairs_per_step,
              config.pairs_per_step > 1 ? "one torch thread per pair"
                                        : (std::to_string(config.num_threads) + " torch threads").c_str(),
              flags.repeats, warmup);
  std::printf("%9s %9s %9s %9s %9s %9s %9s %9s %10s\n", "data*", "superv.", "forward", "loss", "metrics", "backward",
              "optim.", "step", "peakRSS");
  auto median = [&](double TrainingStepTimes::*stage) {
    std::vector<double> v;
    for (const auto& t : times) v.push_back(t.*stage);
    return Median(v);
  };
  std::vector<double> totals, walls;
  for (const auto& t : times) totals.push_back(t.Total()), walls.push_back(t.step_wall);
  std::printf("%9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %8.0fMB\n", median(&TrainingStepTimes::data),
              median(&TrainingStepTimes::supervision), median(&TrainingStepTimes::forward),
              median(&TrainingStepTimes::loss), median(&TrainingStepTimes::metrics),
              median(&TrainingStepTimes::backward), median(&TrainingStepTimes::optimizer), Median(totals),
              PeakRssMegabytes());
  std::printf("* data: generating the pair; training does it on a second thread during the previous step\n");
  std::printf("whole step %.1f ms for %d pairs: %.1f ms per pair%s\n", Median(walls), config.pairs_per_step,
              Median(walls) / config.pairs_per_step,
              config.pairs_per_step > 1 ? " (the stage columns are one pair's, the pairs run side by side)" : "");
  std::printf("forward by stage:");
  for (const auto& [stage, ms] : times.front().forward_stages) {
    std::vector<double> v;
    for (const auto& t : times) v.push_back(t.forward_stages.count(stage) ? t.forward_stages.at(stage) : 0.0);
    std::printf(" %s %.1f", stage.c_str(), Median(v));
  }
  std::printf("\n");
}

}  // namespace

void RegisterBenchCommand(CLI::App& app) {
  auto flags = std::make_shared<BenchFlags>();
  auto* cmd = app.add_subcommand("bench", "Per-stage milliseconds and peak RSS of the matcher");
  cmd->add_option("--sizes", flags->sizes, "Comma-separated WIDTHxHEIGHT list")->capture_default_str();
  cmd->add_option("--image0", flags->image0, "Real image instead of noise (resized to each size)");
  cmd->add_option("--image1", flags->image1, "Second real image");
  cmd->add_option("--repeats", flags->repeats, "Timed runs per size")->capture_default_str();
  cmd->add_option("--train_config", flags->train_config,
                  "Time training steps of this train config instead (--repeats steps, --num_threads)");
  cmd->add_option("--pairs_per_step", flags->pairs_per_step, "With --train_config: pairs per step (0: the config's)");
  AddMatcherFlags(cmd, &flags->matcher);
  cmd->callback([=] { flags->train_config.empty() ? RunBench(*flags) : RunTrainingBench(*flags); });
}

}  // namespace cgmatch
