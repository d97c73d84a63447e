#include <cstdio>
#include <filesystem>

#include "db_io/colmap_database.h"
#include "db_io/hloc_files.h"
#include "db_io/match_import_job.h"
#include "plugin/commands.h"
#include "plugin/progress_bar.h"

namespace cgmatch {
namespace {

// Writes features.h5 and matches.h5 from a database. Scores come from the tables cgmatch
// keeps beside COLMAP's; keypoints or matches from other tools get scores of 1. Both files
// are built under temporary names and renamed into place only when complete: a failed or
// killed export leaves the previous files (or none), and a rerun writes them anew.
void ExportHloc(const std::string& database_path, const std::string& output_path) {
  ColmapDatabase db(database_path, ColmapDatabase::Mode::kOpenExisting);
  std::filesystem::create_directories(output_path);
  const std::string features_path = (std::filesystem::path(output_path) / "features.h5").string();
  const std::string matches_path = (std::filesystem::path(output_path) / "matches.h5").string();
  std::map<image_t, std::string> names;
  std::map<image_t, size_t> num_keypoints;
  HlocFeaturesFile features(features_path, HlocFeaturesFile::Mode::kWrite);
  {
    ProgressBar bar("features", "images");
    const auto images = db.ReadImages();
    for (size_t i = 0; i < images.size(); ++i) {
      names[images[i].image_id] = images[i].name;
      if (!db.ExistsKeypoints(images[i].image_id)) continue;
      HlocFeatures f;
      for (const auto& k : db.ReadKeypoints(images[i].image_id)) f.keypoints.push_back(ColmapToHloc(k));
      f.scores = ReadKeypointScores(db, images[i].image_id);
      if (f.scores.size() != f.keypoints.size()) f.scores.assign(f.keypoints.size(), 1.0f);
      num_keypoints[images[i].image_id] = f.keypoints.size();
      features.Write(images[i].name, f);
      bar.Update(i + 1, images.size());
    }
  }
  HlocMatchesFile matches(matches_path, HlocMatchesFile::Mode::kWrite);
  ProgressBar bar("matches", "pairs");
  const auto pairs = db.ReadMatchedPairs();
  for (size_t i = 0; i < pairs.size(); ++i) {
    const auto [a, b] = pairs[i];
    const auto m = db.ReadMatches(a, b);
    auto scores = ReadMatchScores(db, a, b);
    if (scores.size() != m.size()) scores.assign(m.size(), 1.0f);
    HlocMatches out;
    out.matches0.assign(num_keypoints[a], -1);
    out.scores0.assign(num_keypoints[a], 0.0f);
    for (size_t k = 0; k < m.size(); ++k) {
      if (m[k].idx1 >= out.matches0.size()) {
        throw std::runtime_error(database_path + ": match " + std::to_string(k) + " of pair '" + names[a] + " " +
                                 names[b] + "' refers to a missing keypoint");
      }
      out.matches0[m[k].idx1] = static_cast<int32_t>(m[k].idx2);
      out.scores0[m[k].idx1] = scores[k];
    }
    matches.Write(names[a], names[b], out);
    bar.Update(i + 1, pairs.size());
  }
  // Both complete before either replaces an earlier export.
  features.Commit();
  matches.Commit();
  bar.Finish();
  std::printf("%s: %zu images\n%s: %zu pairs\n", features_path.c_str(), num_keypoints.size(), matches_path.c_str(),
              pairs.size());
}

}  // namespace

void RegisterExportHlocCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("export-hloc", "Write hloc features.h5 and matches.h5 from a COLMAP database");
  auto database_path = std::make_shared<std::string>();
  auto output_path = std::make_shared<std::string>();
  cmd->add_option("--database_path", *database_path, "COLMAP database")->required();
  cmd->add_option("--output_path", *output_path, "Folder for features.h5 and matches.h5")->required();
  cmd->callback([=] { ExportHloc(*database_path, *output_path); });
}

}  // namespace cgmatch
