#include "db_io/hloc_export.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <stdexcept>

#include "db_io/colmap_database.h"
#include "db_io/hloc_files.h"
#include "db_io/match_import_job.h"
#include "db_io/side_tables.h"

namespace cgmatch {

HlocExportResult ExportHloc(const std::string& database_path, const std::string& output_path) {
  ColmapDatabase db(database_path, ColmapDatabase::Mode::kOpenExisting);
  std::filesystem::create_directories(output_path);
  const std::string features_path = (std::filesystem::path(output_path) / "features.h5").string();
  const std::string matches_path = (std::filesystem::path(output_path) / "matches.h5").string();
  std::map<image_t, std::string> names;
  std::map<image_t, size_t> num_keypoints;
  HlocFeaturesFile features(features_path, HlocFeaturesFile::Mode::kWrite);
  {
    const auto images = db.ReadImages();
    for (size_t i = 0; i < images.size(); ++i) {
      names[images[i].image_id] = images[i].name;
      if (!db.ExistsKeypoints(images[i].image_id)) continue;
      HlocFeatures f;
      const auto exact = ReadHlocKeypoints(db, images[i].image_id);
      for (const auto& k : db.ReadKeypoints(images[i].image_id)) f.keypoints.push_back(ColmapToHloc(k));
      if (exact.size() == f.keypoints.size()) {
        for (size_t k = 0; k < exact.size(); ++k) {
          f.keypoints[k] = {exact[k].x, exact[k].y};
          f.scores.push_back(exact[k].score);
        }
      } else {
        const auto scores = ReadKeypointScores(db, images[i].image_id);
        f.scores.assign(scores.begin(), scores.end());
        if (f.scores.size() != f.keypoints.size()) f.scores.assign(f.keypoints.size(), 1.0);
      }
      num_keypoints[images[i].image_id] = f.keypoints.size();
      features.Write(images[i].name, f);
    }
  }
  auto num_keypoints_of = [&](image_t id) {
    const auto it = num_keypoints.find(id);
    return it == num_keypoints.end() ? size_t{0} : it->second;
  };
  HlocMatchesFile matches(matches_path, HlocMatchesFile::Mode::kWrite);
  const auto pairs = db.ReadMatchedPairs();
  for (size_t i = 0; i < pairs.size(); ++i) {
    const auto [low, high] = pairs[i];
    auto m = db.ReadMatches(low, high);
    auto scores = ReadMatchScores(db, low, high);
    if (scores.size() != m.size()) scores.assign(m.size(), 1.0f);
    // The pair in the orientation of cgmatch's pair list (hloc's), else COLMAP's.
    const image_t a = ReadPairImage0(db, low, high).value_or(low);
    const image_t b = a == low ? high : low;
    if (a != low) {
      for (auto& match : m) std::swap(match.idx1, match.idx2);
    }
    // hloc's matches_to_matches0: as long as the highest matched keypoint + 1.
    uint32_t length = 0;
    for (size_t k = 0; k < m.size(); ++k) {
      if (m[k].idx1 >= num_keypoints_of(a) || m[k].idx2 >= num_keypoints_of(b)) {
        throw std::runtime_error(database_path + ": match " + std::to_string(k) + " of pair '" + names[a] + " " +
                                 names[b] + "' refers to a missing keypoint");
      }
      length = std::max(length, m[k].idx1 + 1);
    }
    HlocMatches out;
    out.matches0.assign(length, -1);
    out.scores0.assign(length, 0.0f);
    for (size_t k = 0; k < m.size(); ++k) {
      out.matches0[m[k].idx1] = static_cast<int32_t>(m[k].idx2);
      out.scores0[m[k].idx1] = scores[k];
    }
    matches.Write(names[a], names[b], out);
  }
  // Both written to the disk before either replaces an earlier export: only the two
  // renames lie between the old pair of files and the new one.
  features.Finish();
  matches.Finish();
  features.Publish();
  matches.Publish();
  return {features_path, matches_path, num_keypoints.size(), pairs.size()};
}


}  // namespace cgmatch
