#include "db_io/raw_matches_text.h"

#include <gtest/gtest.h>

#include <fstream>

#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::TempDir;

// The error of reading the text whole, which the streamed source must give too (at
// construction, before any pair is loaded).
std::string ErrorOf(const std::string& text) {
  TempDir dir;
  std::ofstream(dir.File("m.txt")) << text;
  std::string whole, streamed;
  try {
    ReadRawMatchesText(dir.File("m.txt"));
  } catch (const std::runtime_error& e) {
    whole = e.what();
  }
  try {
    TextMatchSource source(dir.File("m.txt"));
  } catch (const std::runtime_error& e) {
    streamed = e.what();
  }
  EXPECT_EQ(whole, streamed);
  return whole.empty() ? "" : whole.substr(whole.find("m.txt"));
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

// The streamed source reads each pair's lines when asked, in any order, and gives exactly the
// matches of reading the file whole: comments, blank lines, empty blocks and a last line
// without its newline included.
TEST(RawMatchesText, StreamedSourceGivesEveryBlockAsParsed) {
  TempDir dir;
  std::ofstream(dir.File("m.txt")) << "# header\na b\n1 2 3 4 0.5\n\n5.5 6 7 8 1\n# between\nb c\n"
                                   << "c d\n0.25 0.75 1 2 0.125\nd e\n9 9 9 9 0.5";
  const std::vector<PairMatches> whole = ReadRawMatchesText(dir.File("m.txt"));
  TextMatchSource source(dir.File("m.txt"));
  ASSERT_EQ(source.Pairs().size(), 4u);
  for (int pass = 0; pass < 2; ++pass) {
    for (size_t k = whole.size(); k-- > 0;) {  // Back to front: every Load seeks.
      EXPECT_EQ(source.Pairs()[k], whole[k].pair);
      const std::vector<RawMatch> loaded = source.Load(whole[k].pair);
      ASSERT_EQ(loaded.size(), whole[k].matches.size()) << k;
      for (size_t i = 0; i < loaded.size(); ++i) {
        EXPECT_EQ(loaded[i].x0, whole[k].matches[i].x0);
        EXPECT_EQ(loaded[i].y1, whole[k].matches[i].y1);
        EXPECT_EQ(loaded[i].score, whole[k].matches[i].score);
      }
    }
  }
  EXPECT_EQ(whole[0].matches.size(), 2u);
  EXPECT_TRUE(whole[1].matches.empty());
  EXPECT_EQ(whole[3].matches.size(), 1u);
}

// Several files as one source, one open at a time; a file that ends on a pair line (no newline)
// gives that pair no matches; a pair in two files is refused naming both.
TEST(RawMatchesText, SeveralFilesAreOneSource) {
  TempDir dir;
  std::ofstream(dir.File("a.txt")) << "a b\n1 2 3 4 0.5\nb c";
  std::ofstream(dir.File("b.txt")) << "c d\n5 6 7 8 1\n";
  TextMatchSources sources({dir.File("a.txt"), dir.File("b.txt")});
  EXPECT_EQ(sources.Pairs(), (std::vector<ImagePair>{{"a", "b"}, {"b", "c"}, {"c", "d"}}));
  for (int pass = 0; pass < 2; ++pass) {
    EXPECT_EQ(sources.Load({"d", "c"}).at(0).x0, ColmapToHloc(7.0f));
    EXPECT_TRUE(sources.Load({"b", "c"}).empty());
    EXPECT_EQ(sources.Load({"a", "b"}).size(), 1u);
  }
  EXPECT_THROW(sources.Load({"a", "d"}), PairSourceError);
  std::ofstream(dir.File("c.txt")) << "b a\n";
  try {
    TextMatchSources twice({dir.File("a.txt"), dir.File("c.txt")});
    ADD_FAILURE() << "a pair in two files was accepted";
  } catch (const RawMatchesParseError& e) {
    EXPECT_NE(std::string(e.what()).find("is in both " + dir.File("a.txt") + " and " + dir.File("c.txt")),
              std::string::npos)
        << e.what();
  }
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
