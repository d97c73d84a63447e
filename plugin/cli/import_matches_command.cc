#include <cstdio>
#include <set>

#include "db_io/hloc_import.h"
#include "db_io/pairs.h"
#include "db_io/raw_matches_text.h"
#include "localization/image_files.h"
#include "plugin/cli/commands.h"
#include "plugin/cli/image_options.h"
#include "plugin/cli/match_job_flags.h"

namespace cgmatch {
namespace {

struct ImportFlags {
  std::string database_path;
  std::string image_path;
  std::string matches_path;
  std::string hloc_features;
  std::string hloc_matches;
  std::string pairs_path;
  ImageOptionFlags image;
  MatchImportOptions job;
};

void RunImport(const ImportFlags& flags) {
  flags.job.Check();
  std::unique_ptr<TextMatchSource> source;
  std::vector<ImagePair> pairs;
  if (!flags.matches_path.empty()) {
    source = std::make_unique<TextMatchSource>(flags.matches_path);
    pairs = source->Pairs();
  } else if (flags.pairs_path.empty()) {
    throw std::invalid_argument("--hloc_matches needs --pairs");
  }
  NewDatabaseGuard guard(flags.database_path);
  ColmapDatabase db(flags.database_path, ColmapDatabase::Mode::kCreateIfMissing);
  guard.Watch(db);

  std::set<std::string> known;
  for (const auto& image : db.ReadImages()) known.insert(image.name);
  if (!flags.image_path.empty()) {
    for (const auto& name : ListImages(flags.image_path)) known.insert(name);
  }
  if (!flags.pairs_path.empty()) {
    pairs = ReadPairsFile(flags.pairs_path, known);
  } else {
    for (const auto& p : pairs) {
      for (const auto* name : {&p.name0, &p.name1}) {
        if (!known.count(*name)) {
          throw std::runtime_error(flags.matches_path + ": image '" + *name + "' is neither in " +
                                   flags.database_path + " nor under --image_path");
        }
      }
    }
  }
  std::set<std::string> needed;
  for (const auto& p : pairs) needed.insert({p.name0, p.name1});
  std::vector<std::string> missing;
  for (const auto& name : needed) {
    if (!db.FindImage(name)) missing.push_back(name);
  }
  if (!missing.empty()) {
    if (flags.image_path.empty()) {
      throw std::invalid_argument("image '" + missing.front() + "' is not in " + flags.database_path +
                                  "; give --image_path to add it");
    }
    const auto added = AddImagesWithProgress(&db, flags.image_path, missing, flags.image.ToOptions());
    for (const auto& why : added.skipped) std::fprintf(stderr, "cgmatch: warning: skipped image %s\n", why.c_str());
    std::vector<ImagePair> kept;
    for (const auto& p : pairs) {
      if (db.FindImage(p.name0) && db.FindImage(p.name1)) kept.push_back(p);
    }
    if (kept.size() != pairs.size()) {
      std::fprintf(stderr, "cgmatch: warning: %zu pairs dropped with their unreadable images\n", pairs.size() - kept.size());
    }
    pairs = std::move(kept);
  }
  if (!source) {  // hloc's files are already quantized: imported as they are.
    if (flags.job.refine_keypoints) {
      throw std::invalid_argument("--refine_keypoints refines cgmatch's quantization; hloc's files are imported as "
                                  "they are (their raw matches are not in them)");
    }
    PrintStats(RunWithProgress([&](const auto& progress, const auto& warn) {
      return ImportHlocFiles(&db, flags.hloc_features, flags.hloc_matches, pairs, flags.job, progress, warn);
    }));
    return;
  }
  MatchImportJob job(&db, pairs, WithRefinementEvidence(flags.job));
  PrintStats(RunMatchJob(job, *source));
}

}  // namespace

void RegisterImportMatchesCommand(CLI::App& app) {
  auto flags = std::make_shared<ImportFlags>();
  auto* cmd = app.add_subcommand("import-matches",
                                 "Quantize raw per-pair matches (text or hloc h5) into keypoints and matches of a "
                                 "COLMAP database");
  cmd->add_option("--database_path", flags->database_path, "COLMAP database (created if missing)")->required();
  cmd->add_option("--image_path", flags->image_path, "Image root; needed for images not yet in the database");
  auto* text = cmd->add_option("--matches_path", flags->matches_path, "Raw matches text file (docs/formats.md)");
  auto* feats = cmd->add_option("--hloc_features", flags->hloc_features, "hloc features.h5");
  auto* matches = cmd->add_option("--hloc_matches", flags->hloc_matches, "hloc matches.h5");
  feats->needs(matches);
  matches->needs(feats);
  text->excludes(matches);
  cmd->add_option("--pairs", flags->pairs_path, "Pairs file (default: the pairs of --matches_path)");
  AddImageOptionFlags(cmd, &flags->image);
  AddMatchJobFlags(cmd, &flags->job);
  cmd->callback([=] {
    if (flags->matches_path.empty() && flags->hloc_matches.empty()) {
      throw std::invalid_argument("import-matches needs --matches_path or --hloc_features/--hloc_matches");
    }
    RunImport(*flags);
  });
}

}  // namespace cgmatch
