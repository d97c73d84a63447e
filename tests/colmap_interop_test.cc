// The database cgmatch writes, read by Debian's colmap 3.8 binary and by the linked COLMAP
// library: synthetic correspondences from the ground-truth cameras of real data sets are
// imported, verified, triangulated with known poses and reconstructed from scratch.
#include <base/database.h>
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>

#include "db_io/colmap_database.h"
#include "db_io/match_import_job.h"
#include "db_io/raw_matches_text.h"
#include "db_io/testing.h"
#include "localization/synthetic/synthetic_scene.h"
#include "tests/integration_util.h"
#include "tests/temple_database.h"

namespace cgmatch {
namespace {

using testing::CanonicalDump;
using testing::Cgmatch;
using testing::RunCommand;
using testing::ModelStat;
using testing::TempDir;
using testing::TempleDatabase;

// import-matches' flags and the bound on the mean reprojection error COLMAP reaches with them.
const std::pair<const char*, double> kQuantizations[] = {
    {"--quantization hloc", 2.0}, {"--quantization centroid", 1.0}, {"--quantization hloc --refine_keypoints", 0.8},
    {"--quantization hloc --refine_keypoints --refine_iterations 0", 0.7}};

TEST(ColmapInterop, PointTriangulatorWithGroundTruthPoses) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  CGMATCH_REQUIRE_COLMAP();
  // Matches are GT projections with 0.5 px noise. hloc's rule puts keypoints on the
  // int(max_error) = 4 px lattice, which bounds the rounding by 2 px per coordinate; the
  // centroid rule keeps them at their matches' centre, about the noise. Here every pair sees the
  // same points, so the ends in a cell are one point and their mean (the refinement with 0
  // iterations) is nearly right already; the refinement makes the tracks agree as well.
  for (const auto& [flags, bound] : kQuantizations) {
    TempleDatabase t(shared_dir, true, flags);
    {
      ColmapDatabase db(t.db, ColmapDatabase::Mode::kOpenExisting);
      EXPECT_GE(db.NumVerifiedPairs(), 40u);  // 16 images x 3 sequential partners = 42 pairs.
    }
    const std::string out = t.dir.File("triangulated");
    std::filesystem::create_directories(out);
    auto r = RunCommand("colmap point_triangulator --database_path " + t.db + " --image_path " + t.images +
                        " --input_path " + t.model + " --output_path " + out);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = RunCommand("colmap model_analyzer --path " + out);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const double points = ModelStat(r.output, "Points");
    const double error = ModelStat(r.output, "Mean reprojection error");
    std::printf("point_triangulator (%s): %.0f points, track length %.2f, %.3f px mean reprojection error\n", flags,
                points, ModelStat(r.output, "Mean track length"), error);
    EXPECT_GT(points, 2000) << flags;
    EXPECT_GT(error, 0) << flags;
    EXPECT_LT(error, bound) << flags;
  }
}

TEST(ColmapInterop, MapperReconstructsFromScratch) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  CGMATCH_REQUIRE_COLMAP();
  for (const auto& [flags, bound] : kQuantizations) {
    TempleDatabase t(shared_dir, true, flags);
    // hloc's rule repeats keypoint positions (a lattice point on a cell border serves two
    // cells); the mapper must take such a database without aborting.
    size_t repeated = 0;
    {
      ColmapDatabase db(t.db, ColmapDatabase::Mode::kOpenExisting);
      for (const auto& image : db.ReadImages()) {
        std::set<std::pair<float, float>> seen;
        for (const auto& k : db.ReadKeypoints(image.image_id)) repeated += !seen.insert({k.x, k.y}).second;
      }
    }
    if (std::string(flags) == "--quantization hloc") EXPECT_GT(repeated, 100u);
    const std::string out = t.dir.File("sparse");
    std::filesystem::create_directories(out);
    auto r = RunCommand("colmap mapper --database_path " + t.db + " --image_path " + t.images + " --output_path " +
                        out + " --Mapper.num_threads 2");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = RunCommand("colmap model_analyzer --path " + out + "/0");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const double registered = ModelStat(r.output, "Registered images");
    std::printf("mapper (%s): %zu repeated keypoint positions, %.0f registered images, track length %.2f, %.3f px\n",
                flags, repeated, registered, ModelStat(r.output, "Mean track length"),
                ModelStat(r.output, "Mean reprojection error"));
    EXPECT_GE(registered, 14) << flags;
    EXPECT_LT(ModelStat(r.output, "Mean reprojection error"), bound) << flags;
  }
}

TEST(ColmapInterop, LinkedLibraryAndBinaryReadIdenticalData) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  CGMATCH_REQUIRE_COLMAP();
  TempleDatabase t(shared_dir);
  ColmapDatabase ours(t.db, ColmapDatabase::Mode::kOpenExisting);
  {
    colmap::Database theirs(t.db);
    EXPECT_EQ(theirs.NumImages(), ours.ReadImages().size());
    for (const auto& image : ours.ReadImages()) {
      const auto a = ours.ReadKeypoints(image.image_id);
      const auto b = theirs.ReadKeypoints(image.image_id);
      ASSERT_EQ(a.size(), b.size()) << image.name;
      for (size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a[i].x, b[i].x);
        ASSERT_EQ(a[i].y, b[i].y);
      }
    }
    for (const auto& [id1, id2] : ours.ReadMatchedPairs()) {
      for (const auto& [x, y] : {std::make_pair(id1, id2), std::make_pair(id2, id1)}) {
        const auto a = ours.ReadMatches(x, y);
        const auto b = theirs.ReadMatches(x, y);
        ASSERT_EQ(a.size(), static_cast<size_t>(b.size()));
        for (size_t i = 0; i < a.size(); ++i) {
          ASSERT_EQ(a[i].idx1, b[i].point2D_idx1);
          ASSERT_EQ(a[i].idx2, b[i].point2D_idx2);
        }
      }
    }
  }
  // The binary reads every table and writes it anew: merging with an empty database
  // must give back exactly what we wrote.
  const std::string empty = t.dir.File("empty.db"), merged = t.dir.File("merged.db");
  ASSERT_EQ(RunCommand("colmap database_creator --database_path " + empty).exit_code, 0);
  const auto r = RunCommand("colmap database_merger --database_path1 " + t.db + " --database_path2 " + empty +
                     " --merged_database_path " + merged);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_SAME_DUMP(CanonicalDump(ColmapDatabase(merged, ColmapDatabase::Mode::kOpenExisting)), CanonicalDump(ours));
}

TEST(ColmapInterop, HlocExportImportRoundTrip) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  TempleDatabase t(shared_dir);
  const std::string hloc = t.dir.File("hloc");
  auto r = RunCommand(Cgmatch("export-hloc --database_path " + t.db + " --output_path " + hloc));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string copy = t.dir.File("from_hloc.db");
  r = RunCommand(Cgmatch("database create --database_path " + copy + " --reference_path " + t.model));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(Cgmatch("import-matches --database_path " + copy + " --hloc_features " + hloc + "/features.h5" +
                  " --hloc_matches " + hloc + "/matches.h5 --pairs " + t.pairs));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // hloc's files are imported as they are: the same keypoints, matches and scores, bit for
  // bit (the exact hloc coordinates travel in cgmatch's side table and back).
  ColmapDatabase a(t.db, ColmapDatabase::Mode::kOpenExisting), b(copy, ColmapDatabase::Mode::kOpenExisting);
  const auto pairs = a.ReadMatchedPairs();
  ASSERT_EQ(pairs, b.ReadMatchedPairs());  // Same ids: both databases come from the model.
  size_t compared = 0;
  for (const auto& image : a.ReadImages()) {
    const auto ka = a.ReadKeypoints(image.image_id), kb = b.ReadKeypoints(image.image_id);
    ASSERT_EQ(ka.size(), kb.size()) << image.name;
    for (size_t i = 0; i < ka.size(); ++i) {
      ASSERT_EQ(ka[i].x, kb[i].x) << image.name << " keypoint " << i;
      ASSERT_EQ(ka[i].y, kb[i].y) << image.name << " keypoint " << i;
    }
    EXPECT_EQ(ReadKeypointScores(a, image.image_id), ReadKeypointScores(b, image.image_id)) << image.name;
  }
  for (const auto& [id1, id2] : pairs) {
    const auto ma = a.ReadMatches(id1, id2), mb = b.ReadMatches(id1, id2);
    ASSERT_EQ(ma, mb);
    const auto sa = ReadMatchScores(a, id1, id2), sb = ReadMatchScores(b, id1, id2);
    ASSERT_EQ(sa.size(), sb.size());
    // Match scores pass through hloc's float16.
    for (size_t i = 0; i < sa.size(); ++i) EXPECT_NEAR(sa[i], sb[i], 1e-3 * std::max(1.0f, sa[i]));
    compared += ma.size();
  }
  EXPECT_GT(compared, 10000u);
}

}  // namespace
}  // namespace cgmatch
