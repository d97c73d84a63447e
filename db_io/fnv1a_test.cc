#include "db_io/fnv1a.h"

#include <gtest/gtest.h>

namespace cgmatch {
namespace {

// cgmatch's values (FNV-1a's prime and steps with cgmatch's offset basis, fnv1a.h): stored
// fingerprints depend on these bits. With FNV's own basis "a" would hash to 0xaf63dc4c8601ec8c.
TEST(Fnv1a, TheProjectsValuesAndContinuation) {
  EXPECT_EQ(Fnv1a(""), 0x14650fb0739d0383ull);
  EXPECT_EQ(Fnv1a("a"), 0x44bd8ad473cd9906ull);
  EXPECT_EQ(Fnv1a("foobar"), 0x88fad7c0a8ff07f2ull);
  EXPECT_EQ(Fnv1a("bar", Fnv1a("foo")), Fnv1a("foobar"));
}

}  // namespace
}  // namespace cgmatch
