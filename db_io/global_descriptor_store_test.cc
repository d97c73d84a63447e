#include "db_io/global_descriptor_store.h"

#include <gtest/gtest.h>

#include "db_io/hloc_files.h"
#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::TempDir;

TEST(GlobalDescriptorStore, KeepsDescriptorsAndCodebookAcrossOpenings) {
  TempDir dir;
  const std::string path = dir.File("descriptors.db");
  {
    GlobalDescriptorStore store(path, "vlad64 of net A");
    EXPECT_TRUE(store.Names().empty());
    EXPECT_FALSE(store.ReadCodebook());
    store.WriteCodebook({0.5f, 0.25f});
    store.Write({{"a.jpg", {1, 2, 3}}, {"sub/b.jpg", {4, 5, 6}}});
  }
  GlobalDescriptorStore store(path, "vlad64 of net A");
  EXPECT_EQ(store.Names(), (std::set<std::string>{"a.jpg", "sub/b.jpg"}));
  EXPECT_EQ(store.Read({"sub/b.jpg", "a.jpg"}), (std::vector<std::vector<float>>{{4, 5, 6}, {1, 2, 3}}));
  EXPECT_EQ(*store.ReadCodebook(), (std::vector<float>{0.5f, 0.25f}));
  EXPECT_THROW(store.Read({"missing.jpg"}), std::runtime_error);
  // Another dimension is refused and the batch is not half written.
  EXPECT_THROW(store.Write({{"c.jpg", {1, 2, 3}}, {"d.jpg", {1, 2}}}), std::invalid_argument);
  EXPECT_EQ(store.Names().size(), 2u);
}

TEST(GlobalDescriptorStore, RefusesAnotherExtractorUnlessReplaced) {
  TempDir dir;
  const std::string path = dir.File("descriptors.db");
  GlobalDescriptorStore(path, "gem of net A").Write({{"a.jpg", {1, 0}}});
  try {
    GlobalDescriptorStore other(path, "gem of net B");
    FAIL() << "another extractor was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("another extractor (gem of net A)"), std::string::npos) << e.what();
  }
  GlobalDescriptorStore replaced(path, "gem of net B", GlobalDescriptorStore::Stored::kReplace);
  EXPECT_TRUE(replaced.Names().empty());
}

TEST(HlocGlobalFeaturesFile, RoundTripInHlocLayout) {
  TempDir dir;
  const std::string path = dir.File("global-feats.h5");
  {
    HlocGlobalFeaturesFile file(path, HlocGlobalFeaturesFile::Mode::kWrite);
    file.Write("db/1.jpg", {0.6f, 0.8f, 0});
    file.Write("q.jpg", {0, 0, 1});
    file.SetExtractor("vlad of cgmatch_tiny");
    EXPECT_THROW(file.Write("empty.jpg", {}), std::invalid_argument);
    file.Commit();
  }
  HlocGlobalFeaturesFile file(path, HlocGlobalFeaturesFile::Mode::kRead);
  EXPECT_EQ(file.Names(), (std::vector<std::string>{"db/1.jpg", "q.jpg"}));
  EXPECT_EQ(file.Read("db/1.jpg"), (std::vector<float>{0.6f, 0.8f, 0}));
  EXPECT_EQ(file.Extractor(), std::optional<std::string>("vlad of cgmatch_tiny"));
  EXPECT_THROW(file.Read("nope.jpg"), std::runtime_error);
}

}  // namespace
}  // namespace cgmatch
