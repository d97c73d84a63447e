#include "db_io/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "db_io/testing.h"

namespace cgmatch {
namespace {

TEST(AtomicFile, CommitReplacesTheFileWhole) {
  testing::TempDir dir;
  const std::string path = dir.File("out.txt");
  {
    AtomicFile file(path);
    file.Write("first\n");
    EXPECT_FALSE(std::filesystem::exists(path));  // Nothing under the final name yet.
    file.Commit();
  }
  EXPECT_EQ(testing::ReadFileBytes(path), "first\n");
  {
    AtomicFile file(path);
    file.Write("second, never committed\n");
  }
  EXPECT_EQ(testing::ReadFileBytes(path), "first\n");
  EXPECT_FALSE(std::filesystem::exists(TemporaryPathFor(path)));
}

TEST(AtomicFile, UnwritableFolderIsAnErrorNamingTheFile) {
  try {
    AtomicFile file("/nonexistent-folder/out.txt");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("/nonexistent-folder/out.txt: cannot write", 0), 0u) << e.what();
  }
}

// A full disk, simulated with a file-size limit (EFBIG where a full disk gives ENOSPC; the
// same write calls fail). Runs in a child so that the limit does not outlive the test.
TEST(AtomicFile, AFullDiskLeavesThePreviousFileAndNoTemporary) {
  testing::TempDir dir;
  const std::string path = dir.File("out.txt");
  {
    AtomicFile file(path);
    file.Write("previous\n");
    file.Commit();
  }
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{4096, 4096};
    setrlimit(RLIMIT_FSIZE, &limit);
    try {
      AtomicFile file(path);
      file.Write(std::string(1 << 20, 'x'));
      file.Commit();
    } catch (const std::runtime_error& e) {
      _exit(std::string(e.what()).find(path + ": write error") == 0 ? 0 : 2);
    }
    _exit(3);  // The full write was reported as a success.
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(testing::ReadFileBytes(path), "previous\n");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1);
}

TEST(AtomicFile, AKilledWritersTemporaryIsRemovedByTheNextWriter) {
  testing::TempDir dir;
  const std::string path = dir.File("out.txt");
  const pid_t zombie = fork();
  ASSERT_GE(zombie, 0);
  if (zombie == 0) _exit(0);
  // Not reaped yet: a zombie, as a writer killed from outside is until its parent waits.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const std::string stale = path + ".tmp-" + std::to_string(zombie);
  std::ofstream(stale) << "half";
  const std::string alive = path + ".tmp-" + std::to_string(getppid());  // A running process.
  std::ofstream(alive) << "in progress";
  {
    AtomicFile file(path);
    file.Write("whole\n");
    file.Commit();
  }
  waitpid(zombie, nullptr, 0);
  EXPECT_FALSE(std::filesystem::exists(stale));
  EXPECT_TRUE(std::filesystem::exists(alive));
  EXPECT_EQ(testing::ReadFileBytes(path), "whole\n");
}

}  // namespace
}  // namespace cgmatch
