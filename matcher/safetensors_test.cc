#include "matcher/safetensors.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include <unistd.h>

namespace cgmatch {
namespace {

std::vector<uint8_t> Build(const std::string& header, size_t data_bytes) {
  std::vector<uint8_t> bytes(8);
  uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) bytes[i] = static_cast<uint8_t>(n >> (8 * i));
  bytes.insert(bytes.end(), header.begin(), header.end());
  bytes.resize(bytes.size() + data_bytes, 0);
  return bytes;
}

std::string ErrorOf(const std::vector<uint8_t>& bytes) {
  try {
    ParseSafetensors(bytes, "w.safetensors");
  } catch (const SafetensorsError& e) {
    return e.what();
  }
  return "";
}

TEST(Safetensors, RoundTripsEveryDtype) {
  SafetensorsFile file;
  file.metadata["format"] = "pt";
  RawTensor f32{Dtype::kF32, {2, 3}, std::vector<uint8_t>(24, 1)};
  RawTensor f16{Dtype::kF16, {4}, std::vector<uint8_t>(8, 2)};
  RawTensor bf16{Dtype::kBF16, {1, 1}, std::vector<uint8_t>(2, 3)};
  RawTensor i64{Dtype::kI64, {}, std::vector<uint8_t>(8, 4)};
  file.tensors = {{"a.weight", f32}, {"b", f16}, {"c", bf16}, {"d.num_batches_tracked", i64}};
  const std::string path = (std::filesystem::temp_directory_path() / "cgmatch_st_test.safetensors").string();
  WriteSafetensors(path, file);
  const auto back = ReadSafetensors(path);
  std::filesystem::remove(path);
  EXPECT_EQ(back.metadata.at("format"), "pt");
  ASSERT_EQ(back.tensors.size(), 4u);
  EXPECT_EQ(back.tensors.at("a.weight").shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(back.tensors.at("b").data, f16.data);
  EXPECT_EQ(back.tensors.at("c").dtype, Dtype::kBF16);
  EXPECT_EQ(back.tensors.at("d.num_batches_tracked").shape.size(), 0u);
}

TEST(Safetensors, WritingThroughASymlinkKeepsTheLinkAndAFolderIsNoWeightsFile) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("cgmatch_st_link_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "real.safetensors") << "old";
  fs::create_symlink("real.safetensors", dir / "link.safetensors");
  SafetensorsFile file;
  file.tensors = {{"w", RawTensor{Dtype::kF32, {1}, std::vector<uint8_t>(4, 7)}}};
  WriteSafetensors((dir / "link.safetensors").string(), file);
  EXPECT_TRUE(fs::is_symlink(dir / "link.safetensors"));
  EXPECT_EQ(ReadSafetensors((dir / "real.safetensors").string()).tensors.at("w").data, std::vector<uint8_t>(4, 7));
  try {
    ReadSafetensors(dir.string());
    ADD_FAILURE() << "a folder was read as weights";
  } catch (const SafetensorsError& e) {
    EXPECT_EQ(std::string(e.what()), dir.string() + ": is a folder, not a weights file (.safetensors)");
  }
  fs::remove_all(dir);
}

TEST(Safetensors, RejectsTruncatedFiles) {
  EXPECT_EQ(ErrorOf({1, 2, 3}), "w.safetensors: truncated (no header length)");
  auto bytes = Build(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})", 8);
  bytes.resize(bytes.size() - 4);  // Data cut short.
  EXPECT_NE(ErrorOf(bytes).find("tensor 'a': data_offsets [0, 8) outside the 4-byte data section"), std::string::npos);
  auto header_cut = Build(R"({"a":{"dtype":"F32"})", 0);
  header_cut.resize(12);
  EXPECT_NE(ErrorOf(header_cut).find("runs past the end"), std::string::npos);
}

TEST(Safetensors, RejectsBadHeaders) {
  EXPECT_NE(ErrorOf(Build("{not json", 0)).find("not valid JSON"), std::string::npos);
  EXPECT_NE(ErrorOf(Build("[1,2]", 0)).find("not a JSON object"), std::string::npos);
  EXPECT_NE(ErrorOf(Build(R"({"a":{"dtype":"F32","shape":[1]}})", 4)).find("needs dtype, shape and two data_offsets"),
            std::string::npos);
  std::vector<uint8_t> huge(8, 0xff);
  EXPECT_NE(ErrorOf(huge).find("exceeds the 100 MB limit"), std::string::npos);
}

TEST(Safetensors, RejectsWrongDtypeShapeAndOffsets) {
  EXPECT_NE(ErrorOf(Build(R"({"a":{"dtype":"F64","shape":[1],"data_offsets":[0,8]}})", 8))
                .find("tensor 'a': unsupported dtype 'F64'"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Build(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", 8))
                .find("tensor 'a': holds 8 bytes, its dtype and shape need 12"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Build(R"({"a":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}})", 4)).find("non-negative"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Build(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[8,4]}})", 8)).find("outside"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Build(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                          R"("b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})",
                          12))
                .find("overlap"),
            std::string::npos);
}

}  // namespace
}  // namespace cgmatch
