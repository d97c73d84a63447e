// The safetensors reader under the mutation fuzzer (db_io/fuzzing.h): header length,
// JSON, offsets, dtypes and shapes of a small valid file, mutated.
#include <gtest/gtest.h>

#include "db_io/fuzzing.h"
#include "matcher/safetensors.h"

namespace cgmatch {
namespace {

TEST(ParserFuzz, SafetensorsFiles) {
  testing::FuzzParser<SafetensorsError>(
      "safetensors", testing::FuzzIterations(3000), "w.safetensors", [](const std::string& bytes) {
        const SafetensorsFile file =
            ParseSafetensors(std::vector<uint8_t>(bytes.begin(), bytes.end()), "w.safetensors");
        for (const auto& [name, tensor] : file.tensors) {
          EXPECT_EQ(static_cast<size_t>(tensor.NumElements()) * DtypeSize(tensor.dtype), tensor.data.size()) << name;
        }
      });
}

}  // namespace
}  // namespace cgmatch
