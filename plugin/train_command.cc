#include <csignal>
#include <cstdio>

#include "matcher/training/trainer.h"
#include "plugin/commands.h"
#include "plugin/progress_bar.h"

namespace cgmatch {

void RegisterTrainCommand(CLI::App& app) {
  auto config_path = std::make_shared<std::string>();
  auto output_path = std::make_shared<std::string>();
  auto resume = std::make_shared<bool>(false);
  auto* cmd = app.add_subcommand("train", "Train the matcher on self-supervised homography pairs");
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
    trainer.Run(*resume, [&](const TrainProgress& p) { bar.Update(static_cast<size_t>(p.step), config.steps); });
    bar.Finish();
    std::printf("%s: log.csv, checkpoint.pt%s\n", output_path->c_str(), "");
  });
}

}  // namespace cgmatch
