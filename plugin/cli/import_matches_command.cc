#include <cstdio>

#include "plugin/cli/cli_progress.h"
#include "plugin/cli/commands.h"
#include "plugin/cli/image_options.h"
#include "plugin/cli/match_job_flags.h"
#include "plugin/import_step.h"

namespace cgmatch {
namespace {

struct ImportFlags {
  ImportMatchesOptions options;
  ImageOptionFlags image;
};

void PrintImportResult(const ImportMatchesResult& result) {
  for (const auto& why : result.skipped_images) std::fprintf(stderr, "cgmatch: warning: skipped image %s\n", why.c_str());
  PrintStats(result.stats);
}

}  // namespace

void RegisterImportMatchesCommand(CLI::App& app) {
  auto flags = std::make_shared<ImportFlags>();
  ImportMatchesOptions& o = flags->options;
  auto* cmd = app.add_subcommand("import-matches",
                                 "Quantize raw per-pair matches (text or hloc h5) into keypoints and matches of a "
                                 "COLMAP database");
  cmd->add_option("--database_path", o.database_path, "COLMAP database (created if missing)")->required();
  cmd->add_option("--image_path", o.image_path, "Image root; needed for images not yet in the database");
  auto* text = cmd->add_option("--matches_path", o.matches_path, "Raw matches text file (docs/formats.md)");
  auto* feats = cmd->add_option("--hloc_features", o.hloc_features, "hloc features.h5");
  auto* matches = cmd->add_option("--hloc_matches", o.hloc_matches, "hloc matches.h5");
  feats->needs(matches);
  matches->needs(feats);
  text->excludes(matches);
  cmd->add_option("--pairs", o.pairs_path, "Pairs file (default: the pairs of --matches_path)");
  AddImageOptionFlags(cmd, &flags->image);
  AddMatchJobFlags(cmd, &o.job);
  cmd->callback([=] {
    flags->options.images = flags->image.ToOptions();
    PrintImportResult(WithCliProgress([&](const StepCallbacks& c) { return ImportMatches(flags->options, c); }));
  });
}

}  // namespace cgmatch
