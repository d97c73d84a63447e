// Outputs that are not regular files, through the real binary: a character device (made in a
// temporary folder with mknod, never the system's own /dev nodes), a FIFO with a reader, a
// symlink, "-" for standard output. None is ever replaced by a regular file; a device that
// refuses the bytes (like /dev/full) is a one-line write error and exit 1. Also the flags
// and inputs whose errors used to say nothing useful: NaN flags, a weights folder, a
// raw-matches line cut short. The device cases need root (CI runs as root) and skip without.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "db_io/testing.h"
#include "tests/integration_util.h"

namespace cgmatch {
namespace {

namespace fs = std::filesystem;
using testing::Cgmatch;
using testing::CommandResult;
using testing::ExpectOneLineError;
using testing::RunCommand;
using testing::TempDir;

bool IsCharacterDevice(const std::string& path) {
  struct stat s {};
  return ::lstat(path.c_str(), &s) == 0 && S_ISCHR(s.st_mode);
}

bool IsFifo(const std::string& path) {
  struct stat s {};
  return ::lstat(path.c_str(), &s) == 0 && S_ISFIFO(s.st_mode);
}

// A folder of images for `pairs exhaustive` (names only are read) and `match-pair`.
struct Images {
  TempDir dir;
  std::string folder, image0, image1;
  Images() {
    const auto r = RunCommand(Cgmatch("example --output_path " + dir.File("ex") + " --num_images 3"));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    folder = dir.File("ex/images");
    image0 = folder + "/view_00.png";
    image1 = folder + "/view_01.png";
  }
  std::string PairsTo(const std::string& output) const {
    return Cgmatch("pairs exhaustive --image_path " + folder + " --output_path " + output);
  }
  std::string MatchPairTo(const std::string& flags) const {
    return Cgmatch("match-pair " + image0 + " " + image1 + " --config cgmatch_tiny " + flags);
  }
};

// mknod in the test's own folder: a node like /dev/null (1, 3) or /dev/full (1, 7). Skips
// when this process may not make device nodes (not root) or the folder's file system
// refuses to open them (nodev).
#define MAKE_DEVICE_OR_SKIP(path, minor)                                                        \
  if (::mknod((path).c_str(), S_IFCHR | 0600, makedev(1, (minor))) != 0) {                      \
    GTEST_SKIP() << "cannot make a device node (needs root): " << std::strerror(errno);         \
  }                                                                                             \
  if (std::FILE* probe = std::fopen((path).c_str(), "wb")) {                                    \
    std::fclose(probe);                                                                         \
  } else {                                                                                      \
    GTEST_SKIP() << (path) << " cannot be opened (a nodev mount?): " << std::strerror(errno);   \
  }

TEST(OutputTargets, ACharacterDeviceIsWrittenInPlaceAndStaysADevice) {
  Images images;
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string null_node = images.dir.File("null"), full_node = images.dir.File("full");
  MAKE_DEVICE_OR_SKIP(null_node, 3);
  MAKE_DEVICE_OR_SKIP(full_node, 7);

  auto r = RunCommand(images.PairsTo(null_node));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(IsCharacterDevice(null_node));
  // A device that refuses the bytes (ENOSPC): one line, exit 1, and still a device.
  r = RunCommand(images.PairsTo(full_node));
  ExpectOneLineError(r, full_node + ": write error (No space left on device)");
  EXPECT_TRUE(IsCharacterDevice(full_node));
  // The network's outputs: raw matches, the visualization (no extension: PNG), the maps (HDF5).
  r = RunCommand(images.MatchPairTo("--output " + full_node));
  ExpectOneLineError(r, full_node + ": write error (No space left on device)");
  r = RunCommand(images.MatchPairTo("--output " + null_node + " --visualize " + full_node));
  ExpectOneLineError(r, full_node + ": write error (No space left on device)");
  r = RunCommand(images.MatchPairTo("--output " + null_node + " --confidence_output " + full_node));
  ExpectOneLineError(r, full_node + ": write error (No space left on device)");
  r = RunCommand(images.MatchPairTo("--output " + null_node + " --visualize " + null_node + " --confidence_output " +
                                    null_node));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(IsCharacterDevice(null_node));
  EXPECT_TRUE(IsCharacterDevice(full_node));
  // Nothing was left beside the nodes either.
  for (const auto& entry : fs::directory_iterator(images.dir.path())) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp-"), std::string::npos) << entry.path();
  }
}

TEST(OutputTargets, AFifoWithAReaderGetsTheWholeOutput) {
  Images images;
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string fifo = images.dir.File("pipe"), copy = images.dir.File("copy.txt"),
                    regular = images.dir.File("regular.txt");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0) << std::strerror(errno);
  ASSERT_EQ(RunCommand(images.PairsTo(regular)).exit_code, 0);
  // The reader runs in the background of the same shell; the command's status is returned.
  auto r = RunCommand("sh -c 'cat " + fifo + " > " + copy + " & " + images.PairsTo(fifo) + "; s=$?; wait; exit $s'");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(IsFifo(fifo));
  EXPECT_EQ(testing::ReadFileBytes(copy), testing::ReadFileBytes(regular));
  // An HDF5 file (seekable files only) is finished aside and streamed in whole.
  r = RunCommand("sh -c 'cat " + fifo + " > " + copy + " & " +
                 images.MatchPairTo("--output " + images.dir.File("m.txt") + " --confidence_output " + fifo) +
                 "; s=$?; wait; exit $s'");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(IsFifo(fifo));
  EXPECT_EQ(testing::ReadFileBytes(copy).substr(0, 8), std::string("\x89HDF\r\n\x1a\n", 8));
}

TEST(OutputTargets, ASymlinkStaysALinkAndItsTargetIsReplaced) {
  Images images;
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string target = images.dir.File("real/pairs.txt"), link = images.dir.File("link.txt"),
                    regular = images.dir.File("regular.txt");
  fs::create_directories(images.dir.File("real"));
  std::ofstream(target) << "old contents\n";
  fs::create_symlink(target, link);
  ASSERT_EQ(RunCommand(images.PairsTo(regular)).exit_code, 0);
  auto r = RunCommand(images.PairsTo(link));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(testing::ReadFileBytes(target), testing::ReadFileBytes(regular));
  // A dangling link (relative, to a file not there yet) creates its target.
  const std::string dangling = images.dir.File("dangling.txt");
  fs::create_symlink("real/new.txt", dangling);
  r = RunCommand(images.PairsTo(dangling));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::is_symlink(dangling));
  EXPECT_EQ(testing::ReadFileBytes(images.dir.File("real/new.txt")), testing::ReadFileBytes(regular));
  // hloc files through a link too.
  const std::string maps_target = images.dir.File("real/maps.h5"), maps_link = images.dir.File("maps.h5");
  fs::create_symlink(maps_target, maps_link);
  r = RunCommand(images.MatchPairTo("--output " + images.dir.File("m.txt") + " --confidence_output " + maps_link));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::is_symlink(maps_link));
  EXPECT_TRUE(fs::is_regular_file(maps_target));
  // A folder is not a file.
  ExpectOneLineError(RunCommand(images.PairsTo(images.dir.File("real"))), images.dir.File("real") + ": is a folder");
}

TEST(OutputTargets, DashIsStandardOutputAndTheSummaryGoesToStandardError) {
  Images images;
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string regular = images.dir.File("regular.txt");
  ASSERT_EQ(RunCommand(images.PairsTo(regular)).exit_code, 0);
  const auto r = RunCommand("sh -c '" + images.PairsTo("-") + " 2>/dev/null'");  // Standard output alone.
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output, testing::ReadFileBytes(regular));
  EXPECT_FALSE(fs::exists("-"));
}

TEST(OutputTargets, NumericFlagsRefuseNanAndInfinity) {
  Images images;
  ASSERT_FALSE(::testing::Test::HasFailure());
  for (const std::string value : {"nan", "NaN", "inf", "-inf", "1e999"}) {
    const auto r = RunCommand(images.MatchPairTo("--output " + images.dir.File("m.txt") + " --match_threshold " + value));
    ExpectOneLineError(r, "--match_threshold: '" + value + "' is not a finite number");
  }
  // A list flag, and a flag of another command.
  ExpectOneLineError(RunCommand(images.MatchPairTo("--output " + images.dir.File("m.txt") + " --scale_search 1.4,nan")),
                     "--scale_search: 'nan' is not a finite number");
  ExpectOneLineError(RunCommand(Cgmatch("example --output_path " + images.dir.File("e2") + " --noise_px inf")),
                     "--noise_px: 'inf' is not a finite number");
  EXPECT_FALSE(fs::exists(images.dir.File("m.txt")));
}

TEST(OutputTargets, UnclearInputsGetErrorsInTheProjectsWords) {
  Images images;
  ASSERT_FALSE(::testing::Test::HasFailure());
  // A folder as the weights file.
  ExpectOneLineError(RunCommand(Cgmatch("match-pair " + images.image0 + " " + images.image1 + " --weights " +
                                        images.folder + " --output " + images.dir.File("m.txt"))),
                     images.folder + ": is a folder, not a weights file");
  // An image format no writer has.
  ExpectOneLineError(RunCommand(images.MatchPairTo("--output " + images.dir.File("m.txt") + " --visualize " +
                                                   images.dir.File("vis.xyz"))),
                     images.dir.File("vis.xyz") + ": cannot write the visualization in the format '.xyz'");
  // A raw-matches line cut to two numbers is a short match line, not a pair of images.
  const std::string matches = images.dir.File("cut.txt");
  std::ofstream(matches) << "view_00.png view_01.png\n10.25 3.5 20 30 0.9\n10.25 3\n";
  ExpectOneLineError(RunCommand(Cgmatch("import-matches --database_path " + images.dir.File("db.db") +
                                        " --image_path " + images.folder + " --matches_path " + matches)),
                     matches + ":3: a match line with 2 numbers, expected 5");
}

}  // namespace
}  // namespace cgmatch
