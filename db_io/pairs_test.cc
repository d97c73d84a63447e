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
