// The temple set with synthetic correspondences from its ground-truth cameras: the shared
// fixture of the integration tests that run COLMAP on a cgmatch database.
#pragma once

#include <regex>
#include <string>

#include "db_io/pairs.h"
#include "db_io/raw_matches_text.h"
#include "db_io/testing.h"
#include "localization/synthetic/synthetic_scene.h"
#include "tests/integration_util.h"

namespace cgmatch::testing {

inline double ModelStat(const std::string& analyzer_output, const std::string& key) {
  std::smatch m;
  const std::regex re(key + R"(:\s*([0-9.eE+-]+))");
  if (!std::regex_search(analyzer_output, m, re)) return -1;
  return std::stod(m[1]);
}

// GT model -> database with the model's ids -> synthetic raw matches -> cgmatch import
// -> colmap geometric verification.
struct TempleDatabase {
  TempDir dir;
  std::string images, model, db, pairs, matches;
  // colmap_verify: let `colmap matches_importer` verify the pairs (else they stay unverified);
  // import_flags: import-matches' quantization flags.
  explicit TempleDatabase(const std::string& shared_dir, bool colmap_verify = true,
                          const std::string& import_flags = "--quantization hloc") {
    images = shared_dir;
    model = shared_dir + "/colmap_gt_model";
    db = dir.File("database.db");
    pairs = dir.File("pairs.txt");
    matches = dir.File("matches.txt");
    auto r = RunCommand(Cgmatch("database create --database_path " + db + " --reference_path " + model));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    r = RunCommand(Cgmatch("pairs sequential --database_path " + db + " --window 3 --output_path " + pairs));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    SyntheticMatchOptions options;
    options.num_points = 4000;
    options.noise_px = 0.5;
    options.outlier_ratio = 0.2;
    options.seed = 1;
    WriteRawMatchesText(matches, SynthesizeMatches(model, ReadPairsFile(pairs, {}), options));
    r = RunCommand(Cgmatch("import-matches --database_path " + db + " --matches_path " + matches + " " + import_flags));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    if (!colmap_verify) return;
    r = RunCommand("colmap matches_importer --database_path " + db + " --match_list_path " + pairs +
            " --match_type pairs --SiftMatching.use_gpu 0");
    EXPECT_EQ(r.exit_code, 0) << r.output;
  }
};

}  // namespace cgmatch::testing
