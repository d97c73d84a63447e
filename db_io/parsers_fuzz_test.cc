// Every text and binary parser of db_io under the mutation fuzzer (db_io/fuzzing.h), with
// the seeds in tests/fuzz_corpus/. The hloc files are fuzzed by structure (datasets of
// random shapes, types and values written through HDF5) rather than by bytes: the HDF5
// library's own byte-level robustness is not ours to test, its use is.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "db_io/colmap_model_files.h"
#include "db_io/fuzzing.h"
#include "db_io/hloc_files.h"
#include "db_io/hloc_import.h"
#include "db_io/pairs.h"
#include "db_io/query_list.h"
#include "db_io/raw_matches_text.h"
#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::FuzzIterations;
using testing::FuzzParser;

constexpr size_t kIterations = 3000;  // Per parser in CI (a few seconds each under ASan).

TEST(ParserFuzz, PairsFiles) {
  FuzzParser<PairsParseError>("pairs", FuzzIterations(kIterations), "pairs.txt",
                              [](const std::string& text) { ParsePairsText(text, "pairs.txt", {}); });
}

TEST(ParserFuzz, RawMatchesText) {
  FuzzParser<RawMatchesParseError>("raw_matches", FuzzIterations(kIterations), "matches.txt",
                                   [](const std::string& text) { ParseRawMatchesText(text, "matches.txt"); });
}

TEST(ParserFuzz, QueryLists) {
  FuzzParser<QueryListParseError>("query_list", FuzzIterations(kIterations), "queries.txt", [](const std::string& text) {
    for (const auto& q : ParseQueryList(text, "queries.txt")) {
      // What the parser accepts must be intrinsics COLMAP's localizer can take (the
      // fuzzer found focal lengths of -1e30 reaching its RANSAC CHECK).
      EXPECT_NO_THROW(CheckCameraIntrinsics(q.camera)) << q.name;
    }
  });
}

TEST(ParserFuzz, PoseFiles) {
  FuzzParser<QueryListParseError>("poses", FuzzIterations(kIterations), "poses.txt",
                                  [](const std::string& text) { ParsePoses(text, "poses.txt"); });
}

// Models are three files: each case mutates one of them.
void FuzzModels(bool binary, size_t iterations) {
  const std::filesystem::path root = std::filesystem::path(CGMATCH_FUZZ_CORPUS) / "colmap_model";
  std::vector<std::array<std::string, 3>> seeds;
  const char* ext = binary ? ".bin" : ".txt";
  for (const auto& entry : std::filesystem::directory_iterator(root)) {
    if (!std::filesystem::exists(entry.path() / (std::string("cameras") + ext))) continue;
    seeds.push_back({testing::ReadFileBytes(entry.path() / (std::string("cameras") + ext)),
                     testing::ReadFileBytes(entry.path() / (std::string("images") + ext)),
                     testing::ReadFileBytes(entry.path() / (std::string("points3D") + ext))});
  }
  std::sort(seeds.begin(), seeds.end());
  ASSERT_FALSE(seeds.empty());
  testing::Mutator mutator(testing::FuzzSeed());
  size_t rejected = 0;
  for (size_t i = 0; i < seeds.size() + iterations; ++i) {
    auto files = seeds[i < seeds.size() ? i : mutator.Below(seeds.size())];
    if (i >= seeds.size()) {
      auto& file = files[mutator.Below(3)];
      file = mutator.Mutate(file);
    }
    try {
      if (binary) {
        CheckColmapModelBinary(files[0], files[1], files[2], "model");
      } else {
        CheckColmapModelText(files[0], files[1], files[2], "model");
      }
    } catch (const ModelFileError& e) {
      ASSERT_GE(i, seeds.size()) << "seed " << i << " rejected: " << e.what();
      ASSERT_EQ(std::string(e.what()).rfind("model", 0), 0u) << e.what();
      ++rejected;
    } catch (const std::exception& e) {
      FAIL() << (binary ? "binary" : "text") << " model case " << i << ": unexpected " << typeid(e).name() << ": "
             << e.what();
    }
  }
  std::printf("fuzz colmap_model (%s): %zu cases, %zu rejected, 0 crashes\n", binary ? "binary" : "text",
              seeds.size() + iterations, rejected);
}

TEST(ParserFuzz, ColmapTextModels) { FuzzModels(false, FuzzIterations(kIterations)); }
TEST(ParserFuzz, ColmapBinaryModels) { FuzzModels(true, FuzzIterations(kIterations)); }

// One dataset of a valid hloc file about half of the time (`rows` x `cols` float32 or
// int32 values in [lo, hi)); otherwise random rank, extent, type and values (NaN, indices
// out of range), or a group where a dataset belongs.
void WriteRandomDataset(hid_t file, const std::string& name, testing::Mutator& rng, hsize_t rows = 0,
                        hsize_t cols = 0, int lo = 0, int hi = 1, bool integer = false) {
  if (rows && rng.Below(2)) {
    const hsize_t dims[2] = {rows, cols};
    std::vector<double> values(rows * (cols ? cols : 1));
    for (auto& v : values) v = lo + static_cast<double>(rng.Below(static_cast<size_t>(hi - lo)));
    const hid_t space = H5Screate_simple(cols ? 2 : 1, dims, nullptr);
    const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    const hid_t dset = H5Dcreate2(file, name.c_str(), integer ? H5T_STD_I32LE : H5T_IEEE_F32LE, space, lcpl,
                                  H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(dset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    H5Dclose(dset);
    H5Pclose(lcpl);
    H5Sclose(space);
    return;
  }
  if (rng.Below(12) == 0) {
    const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    H5Gclose(H5Gcreate2(file, name.c_str(), lcpl, H5P_DEFAULT, H5P_DEFAULT));
    H5Pclose(lcpl);
    return;
  }
  const int rank = 1 + static_cast<int>(rng.Below(3));
  hsize_t dims[3] = {rng.Below(6), 1 + rng.Below(3), 1 + rng.Below(2)};
  const hid_t types[] = {H5T_NATIVE_FLOAT, H5T_NATIVE_DOUBLE, H5T_NATIVE_INT32, H5T_NATIVE_INT64, H5T_NATIVE_UINT8};
  const hid_t type = types[rng.Below(5)];
  size_t n = 1;
  for (int k = 0; k < rank; ++k) n *= dims[k];
  std::vector<double> values(n);
  for (auto& v : values) {
    const size_t pick = rng.Below(6);
    v = pick == 0 ? -1.0 : pick == 1 ? static_cast<double>(rng.Below(8)) : pick == 2 ? 1e9 : pick == 3 ? -7.0
        : pick == 4 ? std::nan("") : static_cast<double>(rng.Below(300));
  }
  const hid_t space = H5Screate_simple(rank, dims, nullptr);
  const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  const hid_t dset = H5Dcreate2(file, name.c_str(), type, space, lcpl, H5P_DEFAULT, H5P_DEFAULT);
  if (dset >= 0 && n) H5Dwrite(dset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
  if (dset >= 0) H5Dclose(dset);
  H5Pclose(lcpl);
  H5Sclose(space);
}

TEST(ParserFuzz, HlocFilesByStructure) {
  testing::TempDir dir;
  const std::string features = dir.File("features.h5"), matches = dir.File("matches.h5");
  testing::Mutator rng(testing::FuzzSeed());
  const size_t iterations = FuzzIterations(kIterations) / 10;  // Each case writes two HDF5 files.
  size_t loaded = 0, rejected = 0;
  for (size_t i = 0; i < iterations; ++i) {
    std::filesystem::remove(features);
    std::filesystem::remove(matches);
    const hid_t f = H5Fcreate(features.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hid_t m = H5Fcreate(matches.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t n[2] = {1 + rng.Below(5), 1 + rng.Below(5)};
    for (int k = 0; k < 2; ++k) {
      const std::string image = k == 0 ? "a.jpg" : "b.jpg";
      if (rng.Below(8)) WriteRandomDataset(f, image + "/keypoints", rng, n[k], 2, 0, 100);
      if (rng.Below(2)) WriteRandomDataset(f, image + "/scores", rng, n[k], 0, 0, 2);
    }
    const bool reversed = rng.Below(2);
    const std::string key = reversed ? "b.jpg/a.jpg" : "a.jpg/b.jpg";
    const hsize_t rows = n[reversed ? 1 : 0], partners = n[reversed ? 0 : 1];
    if (rng.Below(8)) WriteRandomDataset(m, key + "/matches0", rng, rows, 0, -1, static_cast<int>(partners), true);
    if (rng.Below(2)) WriteRandomDataset(m, key + "/matching_scores0", rng, rows, 0, 0, 2);
    H5Fclose(f);
    H5Fclose(m);
    try {
      const HlocFeaturesFile features_file(features, HlocFeaturesFile::Mode::kRead);
      const HlocMatchesFile matches_file(matches, HlocMatchesFile::Mode::kRead);
      const size_t num0 = features_file.Read("a.jpg").keypoints.size();
      ReadHlocPairMatches(matches_file, {"a.jpg", "b.jpg"}, num0, features_file.Read("b.jpg").keypoints.size());
      ++loaded;
    } catch (const std::runtime_error& e) {
      const std::string message = e.what();
      ASSERT_TRUE(message.find("features.h5") != std::string::npos || message.find("matches.h5") != std::string::npos ||
                  message.find("a.jpg") != std::string::npos)
          << "case " << i << ": error names neither file nor pair: " << message;
      ++rejected;
    } catch (const std::exception& e) {
      FAIL() << "case " << i << ": unexpected " << typeid(e).name() << ": " << e.what();
    }
  }
  std::printf("fuzz hloc_h5: %zu cases, %zu loaded, %zu rejected, 0 crashes\n", iterations, loaded, rejected);
  EXPECT_GT(loaded, 0u);
}

}  // namespace
}  // namespace cgmatch
