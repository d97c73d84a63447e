#include <cstdio>

#include "db_io/colmap_database.h"
#include "db_io/pairs.h"
#include "localization/image_files.h"
#include "localization/reference_model.h"
#include "plugin/commands.h"

namespace cgmatch {
namespace {

struct PairsFlags {
  std::string image_path;
  std::string database_path;
  std::string output_path;
};

std::vector<std::string> ImageNames(const PairsFlags& flags) {
  if (!flags.database_path.empty()) {
    ColmapDatabase db(flags.database_path, ColmapDatabase::Mode::kOpenExisting);
    std::vector<std::string> names;
    for (const auto& image : db.ReadImages()) names.push_back(image.name);
    std::sort(names.begin(), names.end());
    return names;
  }
  if (!flags.image_path.empty()) return ListImages(flags.image_path);
  throw std::invalid_argument("give --image_path or --database_path to name the images");
}

void Write(const PairsFlags& flags, const std::vector<ImagePair>& pairs) {
  WritePairsFile(flags.output_path, pairs);
  std::printf("%s: %zu pairs\n", flags.output_path.c_str(), pairs.size());
}

CLI::App* AddCommon(CLI::App* parent, const std::string& name, const std::string& help, PairsFlags* flags,
                    bool needs_images) {
  auto* cmd = parent->add_subcommand(name, help);
  if (needs_images) {
    cmd->add_option("--image_path", flags->image_path, "Image folder (names relative to it)");
    cmd->add_option("--database_path", flags->database_path, "Take the image names from this database");
  }
  cmd->add_option("--output_path", flags->output_path, "Pairs file to write")->required();
  return cmd;
}

}  // namespace

void RegisterPairsCommand(CLI::App& app) {
  auto* pairs = app.add_subcommand("pairs", "Write an image pair list (hloc/COLMAP format: name0 name1 per line)");
  pairs->require_subcommand(1);

  auto flags = std::make_shared<PairsFlags>();
  AddCommon(pairs, "exhaustive", "Every pair of images", flags.get(), true)->callback([=] {
    Write(*flags, ExhaustivePairs(ImageNames(*flags)));
  });

  auto seq_flags = std::make_shared<PairsFlags>();
  auto window = std::make_shared<int>(10);
  auto* seq = AddCommon(pairs, "sequential", "Each image with the next --window images (sorted names)",
                        seq_flags.get(), true);
  seq->add_option("--window", *window, "Number of following images")->capture_default_str();
  seq->callback([=] { Write(*seq_flags, SequentialPairs(ImageNames(*seq_flags), *window)); });

  auto cov_flags = std::make_shared<PairsFlags>();
  auto reference_path = std::make_shared<std::string>();
  auto num_matched = std::make_shared<int>(20);
  auto* cov = AddCommon(pairs, "covisibility", "The images sharing most 3D points in a reference model (hloc)",
                        cov_flags.get(), false);
  cov->add_option("--reference_path", *reference_path, "COLMAP model with 3D points")->required();
  cov->add_option("--num_matched", *num_matched, "Partners per image")->capture_default_str();
  cov->callback([=] {
    Write(*cov_flags, CovisibilityPairs(ModelObservations(ReadReferenceModel(*reference_path)), *num_matched));
  });
}

}  // namespace cgmatch
