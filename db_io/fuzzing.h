// A mutation fuzzer for cgmatch's parsers, run as ordinary tests (and under ASan/UBSan in
// CI): every seed of a corpus under tests/fuzz_corpus/ is mutated many times — byte flips,
// insertions and deletions, duplicated and swapped lines, truncation, and tokens that
// have broken parsers before (huge, negative and non-finite numbers, NUL, separators) —
// and the parser must either accept the input or throw its own error type with a message
// that names the input. Anything else (another exception type, a sanitizer report, a
// crash, a hang) fails the test. Deterministic for a given seed.
//
// CGMATCH_FUZZ_ITERATIONS sets the number of mutated cases per parser (default: kept small
// for CI); CGMATCH_FUZZ_SEED varies the random sequence.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <typeinfo>
#include <vector>

namespace cgmatch::testing {

inline size_t FuzzIterations(size_t default_iterations) {
  const char* env = std::getenv("CGMATCH_FUZZ_ITERATIONS");
  return env ? static_cast<size_t>(std::strtoull(env, nullptr, 10)) : default_iterations;
}

inline uint32_t FuzzSeed() {
  const char* env = std::getenv("CGMATCH_FUZZ_SEED");
  return env ? static_cast<uint32_t>(std::strtoul(env, nullptr, 10)) : 20261217u;
}

// The seed inputs of one parser: every file in tests/fuzz_corpus/<name>/, sorted.
inline std::vector<std::string> FuzzCorpus(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(CGMATCH_FUZZ_CORPUS) / name;
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.is_regular_file()) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<std::string> seeds;
  for (const auto& path : files) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    seeds.push_back(bytes.str());
  }
  return seeds;
}

class Mutator {
 public:
  explicit Mutator(uint32_t seed) : rng_(seed) {}

  std::string Mutate(std::string s) {
    const int rounds = 1 + static_cast<int>(rng_() % 4);
    for (int r = 0; r < rounds; ++r) s = MutateOnce(std::move(s));
    return s;
  }

  size_t Below(size_t n) { return n ? rng_() % n : 0; }

 private:
  std::string MutateOnce(std::string s) {
    static const std::vector<std::string> kTokens = {
        "-1", "0", "-0", "1e30", "-1e30", "1e-320", "nan", "inf", "-inf", "4294967295", "4294967296",
        "18446744073709551615", "9223372036854775808", "-9223372036854775809", "0x10", "1.5",
        " ", "  ", "\t", "\n", "\r\n", "#", std::string(1, '\0'), "\xff", "a b", "PINHOLE", "SIMPLE_RADIAL", "FOV", "99"};
    const size_t pos = Below(s.size() + 1);
    switch (rng_() % 9) {
      case 0:  // Flip a byte.
        if (!s.empty()) s[Below(s.size())] ^= static_cast<char>(1u << (rng_() % 8));
        break;
      case 1:  // Random byte.
        s.insert(pos, 1, static_cast<char>(rng_() % 256));
        break;
      case 2: {  // Delete a range.
        if (!s.empty()) s.erase(Below(s.size()), 1 + Below(16));
        break;
      }
      case 3: {  // Duplicate a range.
        if (!s.empty()) {
          const size_t from = Below(s.size());
          s.insert(pos, s.substr(from, 1 + Below(64)));
        }
        break;
      }
      case 4:  // Truncate.
        s.resize(pos);
        break;
      case 5: {  // Replace a whitespace-separated token by an interesting one.
        const size_t start = s.find_first_not_of(" \n", pos);
        if (start == std::string::npos) break;
        const size_t end = s.find_first_of(" \n", start);
        s.replace(start, (end == std::string::npos ? s.size() : end) - start, kTokens[Below(kTokens.size())]);
        break;
      }
      case 6:  // Insert an interesting token.
        s.insert(pos, kTokens[Below(kTokens.size())]);
        break;
      case 7: {  // Swap two lines (or duplicate one).
        std::vector<std::string> lines;
        std::istringstream in(s);
        for (std::string l; std::getline(in, l);) lines.push_back(l);
        if (lines.empty()) break;
        const size_t a = Below(lines.size()), b = Below(lines.size());
        if (rng_() % 2) {
          std::swap(lines[a], lines[b]);
        } else {
          lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(a), lines[b]);
        }
        s.clear();
        for (const auto& l : lines) s += l + "\n";
        break;
      }
      default:  // Overwrite 1-8 bytes with random ones (binary formats' counts and ids).
        for (size_t k = 0, n = 1 + Below(8); k < n && pos + k < s.size(); ++k) s[pos + k] = static_cast<char>(rng_() % 256);
        break;
    }
    return s;
  }

  std::mt19937 rng_;
};

struct FuzzStats {
  size_t cases = 0;
  size_t accepted = 0;
  size_t rejected = 0;
};

// Runs `parse` on every seed and `iterations` mutants. `parse` throws the parser's own
// error type `Error`; its message must contain `source_name`.
template <typename Error>
FuzzStats FuzzParser(const std::string& corpus, size_t iterations, const std::string& source_name,
                     const std::function<void(const std::string&)>& parse) {
  const std::vector<std::string> seeds = FuzzCorpus(corpus);
  EXPECT_FALSE(seeds.empty()) << "no seeds in tests/fuzz_corpus/" << corpus;
  Mutator mutator(FuzzSeed());
  FuzzStats stats;
  for (size_t i = 0; i < seeds.size() + iterations && !seeds.empty(); ++i) {
    const std::string input = i < seeds.size() ? seeds[i] : mutator.Mutate(seeds[mutator.Below(seeds.size())]);
    ++stats.cases;
    try {
      parse(input);
      ++stats.accepted;
    } catch (const Error& e) {
      ++stats.rejected;
      const std::string message = e.what();
      if (message.find(source_name) == std::string::npos) {
        ADD_FAILURE() << corpus << " case " << i << ": error does not name the input: " << message;
        return stats;
      }
    } catch (const std::exception& e) {
      ADD_FAILURE() << corpus << " case " << i << ": unexpected " << typeid(e).name() << ": " << e.what()
                    << "\ninput (" << input.size() << " bytes): " << ::testing::PrintToString(input.substr(0, 400));
      return stats;
    }
    if (i < seeds.size()) {
      EXPECT_EQ(stats.rejected, 0u) << corpus << ": seed " << i << " is rejected";
    }
  }
  std::printf("fuzz %s: %zu cases, %zu accepted, %zu rejected, 0 crashes\n", corpus.c_str(), stats.cases,
              stats.accepted, stats.rejected);
  return stats;
}

}  // namespace cgmatch::testing
