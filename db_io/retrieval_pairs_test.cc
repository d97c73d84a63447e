#include "db_io/retrieval_pairs.h"

#include <gtest/gtest.h>

namespace cgmatch {
namespace {

TEST(RetrievalPairs, BestFirstWithoutSelfOrNegativeScores) {
  const std::vector<std::string> names = {"a", "b", "c", "d"};
  // Rows: queries a, b; columns: database a..d.
  const std::vector<float> scores = {1.0f, 0.5f, 0.9f, -0.1f,   // a: itself excluded, d negative.
                                     0.2f, 1.0f, 0.2f, 0.7f};   // b: tie between a and c.
  const auto pairs = PairsFromScoreMatrix({"a", "b"}, names, scores, 3);
  const std::vector<ImagePair> expected = {{"a", "c"}, {"a", "b"}, {"b", "d"}, {"b", "a"}, {"b", "c"}};
  EXPECT_EQ(pairs, expected);
  EXPECT_EQ(PairsFromScoreMatrix({"a", "b"}, names, scores, 1), (std::vector<ImagePair>{{"a", "c"}, {"b", "d"}}));
  EXPECT_THROW(PairsFromScoreMatrix({"a"}, names, scores, 1), std::invalid_argument);
  EXPECT_THROW(PairsFromScoreMatrix({"a", "b"}, names, scores, 0), std::invalid_argument);
}

TEST(RetrievalPairs, NamesByPrefixListOrAll) {
  const std::vector<std::string> all = {"db/1.jpg", "db/2.jpg", "query/1.jpg"};
  EXPECT_EQ(SelectRetrievalNames(all, {"query/"}, {}, "query"), (std::vector<std::string>{"query/1.jpg"}));
  EXPECT_EQ(SelectRetrievalNames(all, {"db/2", "query"}, {}, "query"),
            (std::vector<std::string>{"db/2.jpg", "query/1.jpg"}));
  EXPECT_EQ(SelectRetrievalNames(all, {}, {"x.jpg"}, "query"), (std::vector<std::string>{"x.jpg"}));
  EXPECT_EQ(SelectRetrievalNames(all, {}, {}, "query"), all);
  EXPECT_THROW(SelectRetrievalNames(all, {"none/"}, {}, "database"), std::invalid_argument);
}

}  // namespace
}  // namespace cgmatch
