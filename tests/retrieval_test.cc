// `pairs retrieval` on a small real collection: three scenes of ../shared/data and training
// photos as distractors. Through the library (asserted on RetrievalResult) and through the
// real binary (the store, the hloc file, a kill mid-pass, bad input).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "db_io/global_descriptor_store.h"
#include "db_io/hloc_files.h"
#include "db_io/pairs.h"
#include "db_io/sqlite_handle.h"
#include "db_io/testing.h"
#include "plugin/retrieval_step.h"
#include "tests/integration_util.h"

namespace cgmatch {
namespace {

namespace fs = std::filesystem;
using testing::Cgmatch;
using testing::CgmatchKilledAfter;
using testing::ExpectOneLineError;
using testing::RunCommand;
using testing::TempDir;

// root/<scene>/<image> links: 8 temple views, the 6 graf images, 4 fountain views, 8 photos.
std::vector<std::string> LinkCollection(const std::string& shared, const fs::path& root) {
  struct Part {
    std::string scene, folder;
    size_t count;
  };
  const std::vector<Part> parts = {{"temple", "multiview/middlebury_templeSparseRing", 8},
                                   {"graf", "homography/oxford_graf", 6},
                                   {"fountain", "multiview/strecha_fountain-P11/images", 4},
                                   {"train", "train_photos/kodak24", 8}};
  std::vector<std::string> names;
  for (const auto& part : parts) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(fs::path(shared) / part.folder)) {
      const std::string ext = e.path().extension().string();
      if (ext == ".png" || ext == ".jpg") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    fs::create_directories(root / part.scene);
    for (size_t i = 0; i < std::min(part.count, files.size()); ++i) {
      fs::create_symlink(files[i], root / part.scene / files[i].filename());
      names.push_back(part.scene + "/" + files[i].filename().string());
    }
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::string SceneOf(const std::string& name) { return name.substr(0, name.find('/')); }

std::map<std::string, std::vector<std::string>> ByQuery(const std::vector<ImagePair>& pairs) {
  std::map<std::string, std::vector<std::string>> out;
  for (const auto& p : pairs) out[p.name0].push_back(p.name1);
  return out;
}

std::vector<ImagePair> ReadPairs(const std::string& path) { return ReadPairsFile(path, {}); }

class Retrieval : public ::testing::Test {
 protected:
  void SetUp() override {
    if (testing::SharedData().empty()) GTEST_SKIP() << "shared data not found: set CGMATCH_SHARED_DATA";
    images_ = dir_.File("images");
    names_ = LinkCollection(testing::SharedData(), images_);
    ASSERT_EQ(names_.size(), 26u);
  }
  std::string Args(const std::string& extra) const {
    return "pairs retrieval --image_path " + images_ + " --num_matched 5 --num_threads 2 " + extra;
  }
  TempDir dir_;
  std::string images_;
  std::vector<std::string> names_;
};

TEST_F(Retrieval, RanksEachScenesOwnImagesFirst) {
  for (const auto descriptor : {RetrievalMethod::kVlad, RetrievalMethod::kGem}) {
    SCOPED_TRACE(ToString(descriptor));
    RetrievalOptions options;
    options.image_path = images_;
    options.database_images = names_;
    options.query_images = names_;
    options.num_matched = 5;
    options.method = descriptor;
    options.descriptors_path = dir_.File(ToString(descriptor) + ".db");
    const RetrievalResult result = RetrieveImagePairs(options);
    EXPECT_EQ(result.num_computed, names_.size());
    EXPECT_EQ(result.dimension, descriptor == RetrievalMethod::kVlad ? 64 * 128 : 128);
    const auto ranked = ByQuery(result.pairs);
    ASSERT_EQ(ranked.size(), names_.size());
    for (const auto& [query, found] : ranked) {
      ASSERT_EQ(found.size(), 5u) << query;
      EXPECT_EQ(std::count(found.begin(), found.end(), query), 0) << query << " retrieved itself";
      if (SceneOf(query) == "train") continue;  // Distractors have no partners.
      // The two best are of the query's own scene (the default, VLAD: the three best).
      const size_t own = descriptor == RetrievalMethod::kVlad ? 3 : 2;
      for (size_t k = 0; k < own; ++k) EXPECT_EQ(SceneOf(found[k]), SceneOf(query)) << query << " rank " << k;
    }
    // A second run finds every descriptor stored and computes none: the same pairs.
    const RetrievalResult again = RetrieveImagePairs(options);
    EXPECT_EQ(again.num_computed, 0u);
    EXPECT_EQ(again.num_reused, names_.size());
    EXPECT_EQ(again.pairs, result.pairs);
  }
}

TEST_F(Retrieval, ColmapsVocabularyTreeThroughTheLinkedLibrary) {
  RetrievalOptions options;
  options.image_path = images_;
  options.database_images = names_;
  options.query_images = names_;
  options.num_matched = 5;
  options.method = RetrievalMethod::kVocabTree;
  // Small: the test checks the library's route (docs/retrieval.md measures COLMAP's defaults).
  options.vocab_tree.num_visual_words = 256;
  options.vocab_tree.max_num_features = 2048;
  options.vocab_tree.max_image_size = 1024;
  options.vocab_tree.num_threads = 2;
  options.descriptors_path = dir_.File("sift.db");
  const RetrievalResult result = RetrieveImagePairs(options);
  EXPECT_EQ(result.num_computed, names_.size());
  EXPECT_GT(result.codebook_ms, 0);
  EXPECT_TRUE(fs::is_regular_file(dir_.File("sift.db.vocab_tree.bin")));
  const auto ranked = ByQuery(result.pairs);
  ASSERT_EQ(ranked.size(), names_.size());
  for (const auto& [query, found] : ranked) {
    ASSERT_EQ(found.size(), 5u) << query;
    EXPECT_EQ(std::count(found.begin(), found.end(), query), 0) << query << " retrieved itself";
    // Textured scenes: one of the two best is of the query's scene (the temple's few
    // features need the full tree; docs/retrieval.md).
    if (SceneOf(query) != "graf" && SceneOf(query) != "fountain") continue;
    EXPECT_TRUE(SceneOf(found[0]) == SceneOf(query) || SceneOf(found[1]) == SceneOf(query)) << query;
  }
  // Again: the stored SIFT and the kept tree, nothing extracted or learned, the same pairs.
  const RetrievalResult again = RetrieveImagePairs(options);
  EXPECT_EQ(again.num_computed, 0u);
  EXPECT_EQ(again.codebook_ms, 0);
  EXPECT_EQ(again.pairs, result.pairs);
}

TEST_F(Retrieval, DescriptorsRoundTripThroughHlocsLayout) {
  const std::string h5 = dir_.File("global-feats.h5");
  auto r = RunCommand(Cgmatch(Args("--output_path " + dir_.File("pairs.txt") + " --export_global_features " + h5)));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const HlocGlobalFeaturesFile file(h5, HlocGlobalFeaturesFile::Mode::kRead);
  EXPECT_EQ(file.Names(), names_);
  ASSERT_TRUE(file.Extractor());
  // The file holds the store's descriptors, bit for bit.
  const GlobalDescriptorStore store(dir_.File("pairs.txt.descriptors.db"), *file.Extractor());
  const auto stored = store.Read(names_);
  for (size_t i = 0; i < names_.size(); ++i) EXPECT_EQ(file.Read(names_[i]), stored[i]) << names_[i];
  // Given back as the user's descriptors, the same pairs (and no image is read).
  r = RunCommand(Cgmatch("pairs retrieval --global_features " + h5 + " --num_matched 5 --output_path " +
                         dir_.File("from_h5.txt")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(ReadPairs(dir_.File("from_h5.txt")), ReadPairs(dir_.File("pairs.txt")));
  // hloc's query/database split: queries by prefix, the database by list.
  {
    std::ofstream list(dir_.File("db_list.txt"));
    for (const auto& n : names_) {
      if (SceneOf(n) != "graf") list << n << "\n";
    }
  }
  r = RunCommand(Cgmatch("pairs retrieval --global_features " + h5 + " --num_matched 3 --query_prefix graf/ --db_list " +
                         dir_.File("db_list.txt") + " --output_path " + dir_.File("split.txt")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto split = ReadPairs(dir_.File("split.txt"));
  EXPECT_EQ(split.size(), 6u * 3u);
  for (const auto& p : split) {
    EXPECT_EQ(SceneOf(p.name0), "graf");
    EXPECT_NE(SceneOf(p.name1), "graf");
  }
}

TEST_F(Retrieval, AKilledDescriptorPassResumes) {
  auto r = RunCommand(Cgmatch(Args("--output_path " + dir_.File("full.txt"))));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string store = dir_.File("victim.db");
  // Killed (SIGKILL, no cleanup) after 20 descriptors: the first batch of 16 is stored.
  r = RunCommand(CgmatchKilledAfter(20, Args("--descriptors_path " + store + " --output_path " + dir_.File("victim.txt"))));
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_FALSE(fs::exists(dir_.File("victim.txt")));
  {
    const SqliteConnection db(store, false);
    EXPECT_EQ(db.IntegrityCheck(), "ok");
    SqliteStatement count(db, "SELECT count(*) FROM cgmatch_global_descriptors;");
    ASSERT_TRUE(count.Step());
    EXPECT_EQ(count.ColumnInt64(0), 16);
  }
  r = RunCommand(Cgmatch(Args("--descriptors_path " + store + " --output_path " + dir_.File("victim.txt"))));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(ReadPairs(dir_.File("victim.txt")), ReadPairs(dir_.File("full.txt")));
}

TEST_F(Retrieval, BadInputGetsOneLine) {
  // An image that cannot be decoded, named.
  { std::ofstream(images_ + "/train/broken.jpg") << "not a jpeg"; }
  ExpectOneLineError(RunCommand(Cgmatch(Args("--output_path " + dir_.File("p.txt")))), "broken.jpg");
  fs::remove(images_ + "/train/broken.jpg");
  // What was computed before it is kept: the rerun without it finishes from there.
  ASSERT_EQ(RunCommand(Cgmatch(Args("--output_path " + dir_.File("p.txt")))).exit_code, 0);
  // A store made by another extractor is refused, not mixed.
  ExpectOneLineError(RunCommand(Cgmatch(Args("--descriptor gem --output_path " + dir_.File("p.txt")))),
                     "another extractor");
  // A descriptor file whose images disagree in dimension, and one without a queried image.
  const std::string h5 = dir_.File("mixed.h5");
  {
    HlocGlobalFeaturesFile file(h5, HlocGlobalFeaturesFile::Mode::kWrite);
    file.Write("a.jpg", {1, 0, 0});
    file.Write("b.jpg", {0, 1});
    file.Commit();
  }
  ExpectOneLineError(
      RunCommand(Cgmatch("pairs retrieval --global_features " + h5 + " --num_matched 1 --output_path " + dir_.File("q.txt"))),
      "dimensions");
  {
    std::ofstream list(dir_.File("queries.txt"));
    list << "c.jpg\n";
  }
  ExpectOneLineError(RunCommand(Cgmatch("pairs retrieval --global_features " + h5 + " --num_matched 1 --query_list " +
                                        dir_.File("queries.txt") + " --output_path " + dir_.File("q.txt"))),
                     "c.jpg");
}

}  // namespace
}  // namespace cgmatch
