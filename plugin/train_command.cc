#include <csignal>
#include <cstdio>

#include <filesystem>

#include "matcher/training/trainer.h"
#include "plugin/commands.h"
#include "plugin/progress_bar.h"
#include "plugin/training_plot.h"

namespace cgmatch {

void RegisterTrainCommand(CLI::App& app) {
  auto config_path = std::make_shared<std::string>();
  auto output_path = std::make_shared<std::string>();
  auto resume = std::make_shared<bool>(false);
  auto* cmd = app.add_subcommand("train", "Train the matcher on self-supervised homography and rendered pairs");
  cmd->add_option("--config", *config_path, "Training config (JSON, see README)")->required();
  cmd->add_option("--output_path", *output_path, "Run folder: checkpoint.pt, log.csv, final.safetensors")->required();
  cmd->add_flag("--resume", *resume, "Continue from output_path/checkpoint.pt");
  cmd->callback([=] {
    const TrainConfig config = ReadTrainConfig(*config_path);
    // SIGINT/SIGTERM: checkpoint after the current step, then exit.
    std::signal(SIGINT, [](int) { Trainer::RequestStop(); });
    std::signal(SIGTERM, [](int) { Trainer::RequestStop(); });
    Trainer trainer(config, *output_path);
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
    std::printf("%s: log.csv, curves.png, checkpoint.pt, latest.safetensors (final.safetensors when complete)\n",
                output_path->c_str());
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
