// Running the real binaries and finding ../shared/data for the integration tests.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>

namespace cgmatch::testing {

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together.
};

inline CommandResult RunCommand(const std::string& command) {
  CommandResult result;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

// One line on stderr, starting "cgmatch: error: ", and exit code 1.
inline void ExpectOneLineError(const CommandResult& r, const std::string& must_contain) {
  EXPECT_EQ(r.exit_code, 1) << r.output;
  std::string errors;
  std::istringstream lines(r.output);
  int count = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("cgmatch: error: ", 0) == 0) {
      errors = line;
      ++count;
    }
  }
  EXPECT_EQ(count, 1) << r.output;
  EXPECT_NE(errors.find(must_contain), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("Check failed"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("stack trace"), std::string::npos) << r.output;
}

inline std::string Cgmatch(const std::string& args) { return std::string(CGMATCH_BIN) + " " + args; }
#ifdef CGMATCH_KILLABLE_BIN
// The same command line, SIGKILLed by itself after `pairs` matching progress calls.
inline std::string CgmatchKilledAfter(int pairs, const std::string& args) {
  return "CGMATCH_TEST_KILL_AFTER_PAIRS=" + std::to_string(pairs) + " " + CGMATCH_KILLABLE_BIN + " " + args;
}
#endif

// `cgmatch example` written to folder/ex and its raw matches imported into folder/db.db
// (the database path is returned); failures are reported as test failures.
inline std::string ImportedExample(const std::string& folder, int num_images, int num_points = 3000) {
  const std::string ex = folder + "/ex", db = folder + "/db.db";
  auto r = RunCommand(Cgmatch("example --output_path " + ex + " --num_images " + std::to_string(num_images) +
                              " --num_points " + std::to_string(num_points)));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(Cgmatch("import-matches --database_path " + db + " --image_path " + ex + "/images --matches_path " + ex +
                         "/matches.txt"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return db;
}

// CGMATCH_SHARED_DATA overrides ../shared/data; empty when neither exists.
inline std::string SharedData() {
  const char* env = std::getenv("CGMATCH_SHARED_DATA");
  const std::string path = env ? env : CGMATCH_DEFAULT_SHARED_DATA;
  return std::filesystem::is_directory(path) ? path : std::string();
}

// Skips when there is no shared data at all; fails when it is there but incomplete (a
// half-copied data folder must not turn the real-data tests into silent skips).
#define CGMATCH_REQUIRE_SHARED(subdir)                                                                  \
  const std::string shared_dir = ::cgmatch::testing::SharedData() + "/" + (subdir);                    \
  if (::cgmatch::testing::SharedData().empty()) {                                                       \
    GTEST_SKIP() << "shared data not found (" << subdir << "): set CGMATCH_SHARED_DATA or provide ../shared/data"; \
  }                                                                                                     \
  if (!std::filesystem::exists(shared_dir)) {                                                           \
    FAIL() << shared_dir << " is missing from the shared data folder";                                 \
  }

#define CGMATCH_REQUIRE_COLMAP()                                                 \
  if (::cgmatch::testing::RunCommand("colmap help").exit_code != 0) {                   \
    GTEST_SKIP() << "the colmap binary is not on PATH (apt-get install colmap)"; \
  }

}  // namespace cgmatch::testing
