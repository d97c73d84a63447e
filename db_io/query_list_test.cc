#include "db_io/query_list.h"

#include <gtest/gtest.h>

#include <fstream>

#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::TempDir;

template <typename Parse>
std::string ErrorOf(Parse parse, const std::string& text) {
  try {
    parse(text, "q.txt");
  } catch (const QueryListParseError& e) {
    return e.what();
  }
  return "";
}

std::string QueryError(const std::string& text) { return ErrorOf(ParseQueryList, text); }
std::string PoseError(const std::string& text) { return ErrorOf(ParsePoses, text); }

TEST(QueryList, ParsesAachenLines) {
  const auto queries = ParseQueryList(
      "# Aachen style\nquery/night/a.jpg SIMPLE_RADIAL 1600 1200 1469.2 800 600 -0.0353\n\n"
      "q/b.png PINHOLE 640 480 500 501 320 240  # comment\n",
      "q.txt");
  ASSERT_EQ(queries.size(), 2u);
  EXPECT_EQ(queries[0].name, "query/night/a.jpg");
  EXPECT_EQ(CameraModelById(queries[0].camera.model_id).name, std::string("SIMPLE_RADIAL"));
  EXPECT_EQ(queries[0].camera.width, 1600u);
  EXPECT_EQ(queries[0].camera.height, 1200u);
  EXPECT_EQ(queries[0].camera.params, (std::vector<double>{1469.2, 800, 600, -0.0353}));
  EXPECT_TRUE(queries[0].camera.has_prior_focal_length);
  EXPECT_EQ(queries[1].camera.params, (std::vector<double>{500, 501, 320, 240}));
}

TEST(QueryList, EveryMalformedLineNamesFileAndLine) {
  EXPECT_EQ(QueryError("a.jpg PINHOLE 640\n"), "q.txt:1: expected 'name MODEL WIDTH HEIGHT params...', found 3 fields");
  EXPECT_EQ(QueryError("\na.jpg PINHOLE 640 480 500 500 320\n"),
            "q.txt:2: camera model PINHOLE takes 4 parameters, found 3");
  EXPECT_NE(QueryError("a.jpg PINHOL 640 480 500 500 320 240\n").find("q.txt:1: unknown camera model 'PINHOL'"),
            std::string::npos);
  EXPECT_EQ(QueryError("a.jpg PINHOLE 640 48x 500 500 320 240\n"), "q.txt:1: height '48x' is not a finite number");
  EXPECT_EQ(QueryError("a.jpg PINHOLE -640 480 500 500 320 240\n"), "q.txt:1: width '-640' is not a positive integer");
  EXPECT_EQ(QueryError("a.jpg PINHOLE 640 480 nan 500 320 240\n"), "q.txt:1: parameter 'nan' is not a finite number");
  EXPECT_EQ(QueryError("a.jpg SIMPLE_PINHOLE 640 480 0 320 240\n"),
            "q.txt:1: query 'a.jpg': focal length 0.000000 is outside [1e-3, 1e3] x 640 px (the image's larger side)");
  // The fuzzer's finds: a second focal of -1e30 and an absurd first one reached COLMAP's
  // RANSAC (`Check failed: max_error > 0`).
  for (const char* line : {"a.jpg PINHOLE 640 480 500 -1e30 320 240\n", "a.jpg PINHOLE 640 480 1e30 500 320 240\n",
                           "a.jpg SIMPLE_RADIAL 640 480 -500 320 240 0\n"}) {
    EXPECT_NE(QueryError(line).find("q.txt:1: query 'a.jpg': focal length"), std::string::npos) << line;
  }
  EXPECT_EQ(QueryError("a.jpg SIMPLE_PINHOLE 640 480 5 320 240\na.jpg SIMPLE_PINHOLE 640 480 5 320 240\n"),
            "q.txt:2: query 'a.jpg' listed twice");
  EXPECT_EQ(QueryError(std::string("a\0b", 3)), "q.txt:1: binary data, not a query list");
}

TEST(QueryList, WriteThenReadRoundTrips) {
  TempDir dir;
  const auto queries = ParseQueryList("a.jpg OPENCV 640 480 500.125 499.875 320.5 240.25 0.01 -0.002 1e-4 2e-5\n", "q");
  WriteQueryList(dir.File("q.txt"), queries);
  const auto back = ReadQueryList(dir.File("q.txt"));
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].camera.params, queries[0].camera.params);
  EXPECT_EQ(back[0].camera.model_id, queries[0].camera.model_id);
  EXPECT_TRUE(ParseQueryList("# nothing\n\n", "q").empty());
  EXPECT_THROW(ReadQueryList(dir.File("missing.txt")), QueryListParseError);
}

TEST(QueryList, NameListsTakeTheFirstField) {
  TempDir dir;
  std::ofstream(dir.File("names.txt")) << "# night\na.jpg\nb.jpg PINHOLE 640 480 500 500 320 240\n";
  EXPECT_EQ(ReadNameList(dir.File("names.txt")), (std::vector<std::string>{"a.jpg", "b.jpg"}));
  std::ofstream(dir.File("twice.txt")) << "a.jpg\n\na.jpg\n";
  try {
    ReadNameList(dir.File("twice.txt"));
    FAIL();
  } catch (const QueryListParseError& e) {
    EXPECT_EQ(std::string(e.what()), dir.File("twice.txt") + ":3: 'a.jpg' listed twice");
  }
}

TEST(Poses, ParsesNormalizesAndRoundTrips) {
  const auto poses = ParsePoses("a.jpg 2 0 0 0 1 2 3\nb.jpg 0.5 0.5 0.5 0.5 -1e3 0 0.25\n", "p");
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses.at("a.jpg").qvec, (std::array<double, 4>{1, 0, 0, 0}));
  EXPECT_EQ(poses.at("a.jpg").tvec, (std::array<double, 3>{1, 2, 3}));
  TempDir dir;
  WritePoses(dir.File("poses.txt"), {{"b.jpg", poses.at("b.jpg")}, {"a.jpg", poses.at("a.jpg")}});
  const auto back = ReadPoses(dir.File("poses.txt"));
  EXPECT_EQ(back.at("b.jpg").qvec, poses.at("b.jpg").qvec);
  EXPECT_EQ(back.at("b.jpg").tvec, poses.at("b.jpg").tvec);
}

TEST(Poses, EveryMalformedLineNamesFileAndLine) {
  EXPECT_EQ(PoseError("a.jpg 1 0 0 0 1 2\n"), "q.txt:1: expected 'name qw qx qy qz tx ty tz', found 7 fields");
  EXPECT_EQ(PoseError("a.jpg 0 0 0 0 1 2 3\n"), "q.txt:1: zero quaternion for 'a.jpg'");
  EXPECT_EQ(PoseError("a.jpg 1 0 0 0 1 2 inf\n"), "q.txt:1: translation component 'inf' is not a finite number");
  EXPECT_EQ(PoseError("a.jpg 1 0 0 0 1 2 3\n#\na.jpg 1 0 0 0 1 2 3\n"), "q.txt:3: pose of 'a.jpg' given twice");
}

}  // namespace
}  // namespace cgmatch
