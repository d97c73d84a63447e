#include <cstdio>
#include <filesystem>

#include "db_io/pairs.h"
#include "db_io/raw_matches_text.h"
#include "localization/synthetic/synthetic_scene.h"
#include "plugin/cli/commands.h"

namespace cgmatch {

void RegisterExampleCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "example", "Generate a scene with known poses: images/, gt_model/, pairs.txt and raw matches.txt");
  auto output_path = std::make_shared<std::string>();
  auto scene = std::make_shared<SyntheticSceneOptions>();
  auto matches = std::make_shared<SyntheticMatchOptions>();
  cmd->add_option("--output_path", *output_path, "Folder to write")->required();
  cmd->add_option("--num_images", scene->num_images, "Views on the ring")->capture_default_str();
  cmd->add_option("--num_points", matches->num_points, "3D points")->capture_default_str();
  cmd->add_option("--noise_px", matches->noise_px, "Pixel noise (std)")->capture_default_str();
  cmd->add_option("--outlier_ratio", matches->outlier_ratio, "Outliers per inlier")->capture_default_str();
  cmd->add_option("--seed", matches->seed, "Random seed")->capture_default_str();
  cmd->callback([=] {
    WriteSyntheticScene(*output_path, *scene);
    std::vector<std::string> names;
    for (int i = 0; i < scene->num_images; ++i) {
      char name[32];
      std::snprintf(name, sizeof(name), "view_%02d.png", i);
      names.push_back(name);
    }
    const auto pairs = SequentialPairs(names, 3);
    const std::filesystem::path root(*output_path);
    WritePairsFile((root / "pairs.txt").string(), pairs);
    const auto blocks = SynthesizeMatches((root / "gt_model").string(), pairs, *matches);
    WriteRawMatchesText((root / "matches.txt").string(), blocks);
    size_t total = 0;
    for (const auto& b : blocks) total += b.matches.size();
    std::printf("%s: %d images, %zu pairs, %zu raw matches\n", output_path->c_str(), scene->num_images, pairs.size(),
                total);
  });
}

}  // namespace cgmatch
