#include "db_io/raw_matches_text.h"

#include <gtest/gtest.h>

#include <fstream>

#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::TempDir;

std::string ErrorOf(const std::string& text) {
  TempDir dir;
  std::ofstream(dir.File("m.txt")) << text;
  try {
    ReadRawMatchesText(dir.File("m.txt"));
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    return msg.substr(msg.find("m.txt"));
  }
  return "";
}

TEST(RawMatchesText, RoundTrip) {
  TempDir dir;
  const std::vector<PairMatches> blocks = {{{"a.jpg", "b.jpg"}, {{1.25f, 2, 3, 4, 0.5f}, {5, 6, 7, 8, 1}}},
                                           {{"b.jpg", "c.jpg"}, {}}};
  WriteRawMatchesText(dir.File("m.txt"), blocks);
  const auto back = ReadRawMatchesText(dir.File("m.txt"));
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].pair, (ImagePair{"a.jpg", "b.jpg"}));
  ASSERT_EQ(back[0].matches.size(), 2u);
  EXPECT_EQ(back[0].matches[0].x0, 1.25f);
  EXPECT_EQ(back[0].matches[1].score, 1.0f);
  EXPECT_TRUE(back[1].matches.empty());
}

TEST(RawMatchesText, SourceSwapsReversedPairs) {
  TempDir dir;
  WriteRawMatchesText(dir.File("m.txt"), {{{"a", "b"}, {{1, 2, 3, 4, 0.5f}}}});
  TextMatchSource source(dir.File("m.txt"));
  const auto m = source.Load({"b", "a"});
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].x0, 3);
  EXPECT_EQ(m[0].y1, 2);
  EXPECT_THROW(source.Load({"a", "c"}), PairSourceError);
}

TEST(RawMatchesText, MalformedLinesNameTheLine) {
  EXPECT_EQ(ErrorOf("1 2 3 4 5\n"), "m.txt:1: match line before the first 'name0 name1' line");
  EXPECT_EQ(ErrorOf("a b\n1 2 3 4\n"), "m.txt:2: expected 'name0 name1' or 'x0 y0 x1 y1 score', found 4 fields");
  EXPECT_EQ(ErrorOf("a b\n1 2 x 4 5\n"), "m.txt:2: 'x' is not a finite number");
  EXPECT_EQ(ErrorOf("a b\n1 2 nan 4 5\n"), "m.txt:2: 'nan' is not a finite number");
  EXPECT_EQ(ErrorOf("a b\n1 2 3 4 -1\n"), "m.txt:2: negative score -1");
  EXPECT_EQ(ErrorOf("a a\n"), "m.txt:1: self-pair 'a'");
  EXPECT_EQ(ErrorOf("a b\n# c\nb a\n"), "m.txt:3: pair 'b a' appears twice");
  EXPECT_EQ(ErrorOf("a b\n1 2 3 4 5\n1 2 3"), "m.txt:3: expected 'name0 name1' or 'x0 y0 x1 y1 score', found 3 fields");
}

}  // namespace
}  // namespace cgmatch
