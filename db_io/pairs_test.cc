#include "db_io/pairs.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "db_io/atomic_file.h"
#include "db_io/testing.h"

namespace cgmatch {
namespace {

const std::set<std::string> kNames = {"a.jpg", "b.jpg", "c.jpg", "d/e.jpg"};

std::string ErrorOf(const std::string& text, const std::set<std::string>& names = kNames) {
  try {
    ParsePairsText(text, "pairs.txt", names);
  } catch (const PairsParseError& e) {
    return e.what();
  }
  return "";
}

TEST(Pairs, ParsesCommentsBlankLinesAndWhitespace) {
  const auto pairs = ParsePairsText("# header\n\na.jpg b.jpg\n  c.jpg\td/e.jpg  # trailing\n\r\n", "p", kNames);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0], (ImagePair{"a.jpg", "b.jpg"}));
  EXPECT_EQ(pairs[1], (ImagePair{"c.jpg", "d/e.jpg"}));
}

TEST(Pairs, DeduplicatesReversedPairsKeepingTheFirst) {
  const auto pairs = ParsePairsText("a.jpg b.jpg\nb.jpg a.jpg\na.jpg b.jpg\nb.jpg c.jpg\n", "p", kNames);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0], (ImagePair{"a.jpg", "b.jpg"}));
  EXPECT_EQ(pairs[1], (ImagePair{"b.jpg", "c.jpg"}));
}

// hloc groups a pairs file by its first names before it drops reversed duplicates, so the
// orientation kept is the first one in that grouped order, not in the file's order.
TEST(Pairs, DeduplicationKeepsTheOrientationHlocKeeps) {
  const auto pairs = ParsePairsText("a.jpg c.jpg\nb.jpg a.jpg\na.jpg b.jpg\n", "p", kNames);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0], (ImagePair{"a.jpg", "c.jpg"}));
  EXPECT_EQ(pairs[1], (ImagePair{"a.jpg", "b.jpg"}));
}

TEST(Pairs, EveryMalformedLineNamesFileAndLine) {
  EXPECT_EQ(ErrorOf("a.jpg b.jpg\na.jpg\n"), "pairs.txt:2: expected two image names, found 1 fields");
  EXPECT_EQ(ErrorOf("a.jpg b.jpg c.jpg\n"), "pairs.txt:1: expected two image names, found 3 fields");
  EXPECT_EQ(ErrorOf("\n\na.jpg a.jpg\n"), "pairs.txt:3: self-pair 'a.jpg'");
  EXPECT_EQ(ErrorOf("a.jpg x.jpg\n"), "pairs.txt:1: unknown image 'x.jpg'");
  EXPECT_EQ(ErrorOf(std::string("a.jpg b.jpg\n\x01\x02\0\x05", 16)), "pairs.txt:2: binary data, not a pairs list");
  // Truncated in the middle of a line: the half line has one field.
  EXPECT_EQ(ErrorOf("a.jpg b.jpg\nc.j"), "pairs.txt:2: expected two image names, found 1 fields");
  EXPECT_EQ(ErrorOf("a.jpg b.jpg\n", {}), "");  // No name list: any names are accepted.
}

TEST(Pairs, MissingFileOrAFolderIsAnError) {
  EXPECT_THROW(ReadPairsFile("/nonexistent/pairs.txt", {}), PairsParseError);
  testing::TempDir dir;
  try {
    ReadPairsFile(dir.path().string(), {});  // Was read as an empty list.
    FAIL();
  } catch (const PairsParseError& e) {
    EXPECT_EQ(std::string(e.what()), dir.path().string() + ": is a folder, not a pairs file");
  }
}

TEST(Pairs, HashInsideANameIsPartOfTheName) {
  const auto pairs = ParsePairsText("img#1.jpg img#2.jpg # the comment\n#a.jpg b.jpg\n", "p", {});
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0], (ImagePair{"img#1.jpg", "img#2.jpg"}));
}

TEST(Pairs, NamesThatCannotBeReadBackAreNotWritten) {
  testing::TempDir dir;
  const std::string path = dir.File("pairs.txt");
  WritePairsFile(path, {{"img#1.jpg", "b.jpg"}});
  EXPECT_EQ(ReadPairsFile(path, {}).at(0).name0, "img#1.jpg");  // Round trip.
  for (const auto& bad : {ImagePair{"a b.jpg", "c.jpg"}, ImagePair{"a.jpg", "#c.jpg"}, ImagePair{"a.jpg", "t\tb.jpg"}}) {
    EXPECT_THROW(WritePairsFile(path, {bad}), std::invalid_argument) << bad.name0 << " " << bad.name1;
    EXPECT_EQ(ReadPairsFile(path, {}).at(0).name0, "img#1.jpg");  // The earlier file is untouched.
  }
  EXPECT_FALSE(std::filesystem::exists(TemporaryPathFor(path)));
}

TEST(Pairs, ExhaustiveFormsEveryUnorderedPairOnce) {
  const auto pairs = ExhaustivePairs({"a", "b", "c", "d"});
  EXPECT_EQ(pairs.size(), 6u);
  EXPECT_EQ(pairs.front(), (ImagePair{"a", "b"}));
  EXPECT_EQ(pairs.back(), (ImagePair{"c", "d"}));
}

TEST(Pairs, SequentialUsesAWindowOverSortedNames) {
  const auto pairs = SequentialPairs({"d", "a", "c", "b"}, 2);
  const std::vector<ImagePair> expected = {{"a", "b"}, {"a", "c"}, {"b", "c"}, {"b", "d"}, {"c", "d"}};
  EXPECT_EQ(pairs, expected);
  EXPECT_THROW(SequentialPairs({"a"}, 0), std::invalid_argument);
}

TEST(Pairs, SelectScoredPairsByThresholdAndPerImageRank) {
  const std::vector<ImagePair> pairs = {{"a", "b"}, {"a", "c"}, {"a", "d"}, {"b", "c"}, {"b", "d"}, {"c", "d"}};
  const std::vector<double> scores = {0.9, 0.2, 0.6, 0.6, 0.1, 0.3};
  const auto names = [](const std::vector<ImagePair>& kept) {
    std::vector<std::string> out;
    for (const auto& p : kept) out.push_back(p.name0 + p.name1);
    return out;
  };
  EXPECT_EQ(names(SelectScoredPairs(pairs, scores, {})), (std::vector<std::string>{"ab", "ac", "ad", "bc", "bd", "cd"}));
  EXPECT_EQ(names(SelectScoredPairs(pairs, scores, {0.3, 0})), (std::vector<std::string>{"ab", "ad", "bc", "cd"}));
  // Top 1 of each image: a->ab, b->ab, c->bc, d->ad (0.6 before cd's 0.3).
  EXPECT_EQ(names(SelectScoredPairs(pairs, scores, {0, 1})), (std::vector<std::string>{"ab", "ad", "bc"}));
  // The threshold first, then the rank among what is left: d's best left above 0.65 is none.
  EXPECT_EQ(names(SelectScoredPairs(pairs, scores, {0.65, 1})), (std::vector<std::string>{"ab"}));
  // Top 2: cd is the second best of both c and d.
  EXPECT_EQ(names(SelectScoredPairs(pairs, scores, {0, 2})), (std::vector<std::string>{"ab", "ad", "bc", "cd"}));
  EXPECT_THROW(SelectScoredPairs(pairs, {0.1}, {}), std::invalid_argument);
  EXPECT_THROW(SelectScoredPairs(pairs, scores, {0, -1}), std::invalid_argument);
}

// Property: a stricter selection keeps a subset of a looser one, and the loosest keeps all.
TEST(Pairs, StricterSelectionsKeepSubsets) {
  std::vector<ImagePair> pairs;
  std::vector<double> scores;
  uint32_t state = 7;
  const auto next = [&] { return (state = state * 1664525u + 1013904223u) >> 8; };
  for (int i = 0; i < 12; ++i) {
    for (int j = i + 1; j < 12; ++j) {
      pairs.push_back({"i" + std::to_string(i), "i" + std::to_string(j)});
      scores.push_back(static_cast<double>(next() % 1000) / 1000.0);
    }
  }
  const auto keys = [](const std::vector<ImagePair>& kept) {
    std::set<std::string> out;
    for (const auto& p : kept) out.insert(p.name0 + " " + p.name1);
    return out;
  };
  EXPECT_EQ(SelectScoredPairs(pairs, scores, {0, 0}).size(), pairs.size());
  std::set<std::string> previous = keys(pairs);
  for (const double t : {0.0, 0.1, 0.3, 0.5, 0.8, 1.0}) {
    for (const int k : {0, 8, 4, 2, 1}) {
      const auto kept = keys(SelectScoredPairs(pairs, scores, {t, k}));
      const auto looser = keys(SelectScoredPairs(pairs, scores, {t, 0}));
      EXPECT_TRUE(std::includes(looser.begin(), looser.end(), kept.begin(), kept.end())) << t << " " << k;
    }
    const auto at_t = keys(SelectScoredPairs(pairs, scores, {t, 0}));
    EXPECT_TRUE(std::includes(previous.begin(), previous.end(), at_t.begin(), at_t.end())) << t;
    previous = at_t;
  }
}

TEST(Pairs, CovisibilityRanksBySharedPoints) {
  const std::vector<ImageObservations> images = {
      {"a", {1, 2, 3, 4}}, {"b", {1, 2, 3}}, {"c", {4}}, {"d", {9}}};
  const auto top1 = CovisibilityPairs(images, 1);
  // a's best partner is b (3 shared), b's is a, c's is a; d shares nothing.
  const std::vector<ImagePair> expected = {{"a", "b"}, {"c", "a"}};
  EXPECT_EQ(top1, expected);
  EXPECT_EQ(CovisibilityPairs(images, 5).size(), 2u);
}

}  // namespace
}  // namespace cgmatch
