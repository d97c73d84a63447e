#include <csignal>
#include <cstdio>

#include <filesystem>
#include <string>

#include "matcher/matcher.h"
#include "matcher/training/trainer.h"
#include "plugin/cli/commands.h"
#include "plugin/evaluation.h"
#include "plugin/cli/progress_bar.h"
#include "plugin/cli/training_plot.h"

namespace cgmatch {
namespace {

// graf (or any Oxford-style sequence) at every validation: MMA at 1/3/5/10 px and the corner
// AUC at 3/5/10 px of `cgmatch evaluate homography`, with the weights' own sub-pixel method.
RealImageValidation HomographyValidation(const std::string& dataset) {
  CheckHomographyDataset(dataset);  // Before hours of training, not at the first validation.
  return {"mma1,mma3,mma5,mma10,corner_auc3,corner_auc5,corner_auc10", [=](const std::string& weights) {
            MatcherOptions options;
            options.weights = weights;
            const HomographyBenchmark b =
                EvaluateHomographySequence(dataset, MakeEvaluatedMatcher(EvaluationMethod::kNetwork, options).match);
            char row[160];
            std::snprintf(row, sizeof(row), "%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f", b.mean_mma[0], b.mean_mma[2],
                          b.mean_mma[4], b.mean_mma[9], b.corner_auc[0], b.corner_auc[1], b.corner_auc[2]);
            return std::string(row);
          }};
}

}  // namespace

void RegisterTrainCommand(CLI::App& app) {
  auto config_path = std::make_shared<std::string>();
  auto output_path = std::make_shared<std::string>();
  auto resume = std::make_shared<bool>(false);
  auto* cmd = app.add_subcommand("train", "Train the matcher on self-supervised homography and rendered pairs");
  cmd->add_option("--config", *config_path, "Training config (JSON, see docs/training.md)")->required();
  cmd->add_option("--output_path", *output_path, "Run folder: checkpoint.pt, log.csv, final.safetensors")->required();
  cmd->add_flag("--resume", *resume, "Continue from output_path/checkpoint.pt");
  cmd->callback([=] {
    const TrainConfig config = ReadTrainConfig(*config_path);
    // SIGINT/SIGTERM: checkpoint after the current step, then exit.
    std::signal(SIGINT, [](int) { Trainer::RequestStop(); });
    std::signal(SIGTERM, [](int) { Trainer::RequestStop(); });
    Trainer trainer(config, *output_path);
    if (!config.validation_homography_dataset.empty()) {
      trainer.SetRealImageValidation(HomographyValidation(config.validation_homography_dataset));
    }
    ProgressBar bar("training", "steps");
    const std::string log = (std::filesystem::path(*output_path) / "log.csv").string();
    const std::string plot = (std::filesystem::path(*output_path) / "curves.png").string();
    trainer.Run(*resume, [&](const TrainProgress& p) {
      char note[32];
      std::snprintf(note, sizeof(note), "loss %.3f", p.loss);
      bar.Update(static_cast<size_t>(p.step), config.steps, note);
      if (p.step % config.checkpoint_every == 0) WriteTrainingPlot(log, plot);
    });
    bar.Finish();
    WriteTrainingPlot(log, plot);
    std::printf("%s: log.csv, curves.png, checkpoint.pt, latest.safetensors (final.safetensors when complete)%s\n",
                output_path->c_str(),
                config.validation_homography_dataset.empty() ? "" : ", real_validation.csv");
  });

  auto plot_log = std::make_shared<std::string>();
  auto plot_out = std::make_shared<std::string>();
  auto* plot_cmd = app.add_subcommand("plot-training", "PNG of the curves in a training log.csv");
  plot_cmd->add_option("--log", *plot_log, "log.csv of a training run")->required();
  plot_cmd->add_option("--output", *plot_out, "PNG to write")->required();
  plot_cmd->callback([=] {
    WriteTrainingPlot(*plot_log, *plot_out);
    std::printf("%s\n", plot_out->c_str());
  });
}

}  // namespace cgmatch
