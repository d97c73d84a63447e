#include "db_io/atomic_file.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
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

TEST(OutputTarget, RegularNewLinkedAndSpecialPaths) {
  testing::TempDir dir;
  namespace fs = std::filesystem;
  EXPECT_EQ(ResolveOutputTarget("-").kind, OutputTarget::Kind::kStdout);
  const auto fresh = ResolveOutputTarget(dir.File("new.txt"));
  EXPECT_EQ(fresh.kind, OutputTarget::Kind::kReplace);
  EXPECT_EQ(fresh.path, dir.File("new.txt"));
  // Links are followed to the file that gets replaced, relative ones from their own folder.
  fs::create_directories(dir.File("sub"));
  std::ofstream(dir.File("sub/real.txt")) << "x";
  fs::create_symlink("real.txt", dir.File("sub/one.txt"));
  fs::create_symlink("sub/one.txt", dir.File("two.txt"));
  EXPECT_EQ(ResolveOutputTarget(dir.File("two.txt")).path, dir.File("sub/real.txt"));
  fs::create_symlink("sub/missing.txt", dir.File("dangling.txt"));
  EXPECT_EQ(ResolveOutputTarget(dir.File("dangling.txt")).path, dir.File("sub/missing.txt"));
  fs::create_symlink("loop_b", dir.File("loop_a"));
  fs::create_symlink("loop_a", dir.File("loop_b"));
  EXPECT_THROW(ResolveOutputTarget(dir.File("loop_a")), std::runtime_error);
  // Not regular files: written in place, whatever a link says.
  ASSERT_EQ(::mkfifo(dir.File("fifo").c_str(), 0600), 0);
  EXPECT_EQ(ResolveOutputTarget(dir.File("fifo")).kind, OutputTarget::Kind::kInPlace);
  fs::create_symlink(dir.File("fifo"), dir.File("to_fifo"));
  EXPECT_EQ(ResolveOutputTarget(dir.File("to_fifo")).kind, OutputTarget::Kind::kInPlace);
  EXPECT_EQ(ResolveOutputTarget("/dev/null").kind, OutputTarget::Kind::kInPlace);
  EXPECT_EQ(ResolveOutputTarget("/dev/stdout").kind, OutputTarget::Kind::kInPlace);
  try {
    ResolveOutputTarget(dir.File("sub"));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), dir.File("sub") + ": is a folder, not a file");
  }
}

TEST(AtomicFile, ALinkStaysALinkAndAFifoIsStreamedInto) {
  testing::TempDir dir;
  namespace fs = std::filesystem;
  std::ofstream(dir.File("real.txt")) << "old";
  fs::create_symlink("real.txt", dir.File("link.txt"));
  WriteOutputFile(dir.File("link.txt"), "new\n");
  EXPECT_TRUE(fs::is_symlink(dir.File("link.txt")));
  EXPECT_EQ(testing::ReadFileBytes(dir.File("real.txt")), "new\n");
  // A FIFO with a reader (a forked child) gets the bytes and stays a FIFO.
  const std::string fifo = dir.File("fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const pid_t reader = fork();
  ASSERT_GE(reader, 0);
  if (reader == 0) {
    std::ifstream in(fifo);
    std::ostringstream all;
    all << in.rdbuf();
    _exit(all.str() == "through the pipe\n" ? 0 : 3);
  }
  WriteOutputFile(fifo, "through the pipe\n");
  int status = 0;
  ASSERT_EQ(waitpid(reader, &status, 0), reader);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  EXPECT_EQ(fs::status(fifo).type(), fs::file_type::fifo);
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
