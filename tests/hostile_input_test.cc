// What a real collection and a hostile user give the real `cgmatch` binary: pairs without
// a single match, malformed reference models and query intrinsics, full disks, odd image
// files and names, links, usage errors. Each gets one line (`cgmatch: error: ...`, exit 1)
// or a recorded result, never an abort, a half file or an empty database left behind.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "db_io/colmap_database.h"
#include "db_io/raw_matches_text.h"
#include "db_io/testing.h"
#include "tests/integration_util.h"

namespace cgmatch {
namespace {

namespace fs = std::filesystem;
using testing::CanonicalDump;
using testing::Cgmatch;
using testing::CommandResult;
using testing::ExpectOneLineError;
using testing::RunCommand;
using testing::TempDir;

// Binary PGM (COLMAP's reader and OpenCV both read it).
void WritePgm(const std::string& path, int width, int height, const std::function<uint8_t(int, int)>& pixel) {
  std::ofstream out(path, std::ios::binary);
  out << "P5\n" << width << " " << height << "\n255\n";
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) out.put(static_cast<char>(pixel(x, y)));
  }
}

// PNGs of any bit depth and claimed size, by Python's zlib (no encoder in the test);
// without pixels, the IDAT holds a few bytes only, as a decompression bomb's header would.
void WritePng(const std::string& path, int width, int height, int bit_depth, int colour_type, bool with_pixels) {
  const std::string script =
      "import struct,zlib,sys\n"
      "w,h,d,c,px=" + std::to_string(width) + "," + std::to_string(height) + "," + std::to_string(bit_depth) + "," +
      std::to_string(colour_type) + "," + (with_pixels ? "True" : "False") + "\n"
      "ch={0:1,2:3,6:4}[c]\n"
      "def chunk(t,b): return struct.pack('>I',len(b))+t+b+struct.pack('>I',zlib.crc32(t+b)&0xffffffff)\n"
      "raw=b''.join(b'\\0'+bytes((x*7+y*3)%256 for x in range(w*ch*d//8)) for y in range(h)) if px else b''\n"
      "open(sys.argv[1],'wb').write(b'\\x89PNG\\r\\n\\x1a\\n'+chunk(b'IHDR',struct.pack('>IIBBBBB',w,h,d,c,0,0,0))"
      "+chunk(b'IDAT',zlib.compress(raw if px else bytes(64)))+chunk(b'IEND',b''))\n";
  std::ofstream(path + ".py") << script;
  ASSERT_EQ(RunCommand("python3 " + path + ".py " + path).exit_code, 0);
  fs::remove(path + ".py");
}

TEST(HostileInput, APairWithoutASingleMatchIsRecordedAndTheJobFinishes) {
  TempDir dir;
  fs::create_directories(dir.File("images"));
  WritePgm(dir.File("images/black.pgm"), 320, 240, [](int, int) { return 0; });
  std::mt19937 rng(3);
  WritePgm(dir.File("images/noise.pgm"), 320, 240, [&](int, int) { return static_cast<uint8_t>(rng() % 256); });
  std::ofstream(dir.File("pairs.txt")) << "black.pgm noise.pgm\n";
  const std::string db = dir.File("db.db");
  const std::string args = "match --database_path " + db + " --image_path " + dir.File("images") + " --pairs " +
                           dir.File("pairs.txt") + " --config cgmatch_tiny";
  const auto r = RunCommand(Cgmatch(args));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  {
    ColmapDatabase database(db, ColmapDatabase::Mode::kOpenExisting);
    const image_t a = database.FindImage("black.pgm")->image_id, b = database.FindImage("noise.pgm")->image_id;
    ASSERT_TRUE(database.ExistsMatches(a, b));  // Recorded, as COLMAP records such pairs.
    EXPECT_TRUE(database.ReadMatches(a, b).empty());
    EXPECT_EQ(database.NumKeypoints(a), 0u);
    EXPECT_EQ(database.connection().IntegrityCheck(), "ok");
  }
  EXPECT_EQ(RunCommand(Cgmatch(args + " --resume")).exit_code, 0);  // A retry loop finishes.
  // And the hloc export of such a database, read back by import-matches.
  EXPECT_EQ(RunCommand(Cgmatch("export-hloc --database_path " + db + " --output_path " + dir.File("hloc"))).exit_code, 0);
  const auto back = RunCommand(Cgmatch("import-matches --database_path " + dir.File("back.db") + " --image_path " +
                                       dir.File("images") + " --hloc_features " + dir.File("hloc/features.h5") +
                                       " --hloc_matches " + dir.File("hloc/matches.h5") + " --pairs " +
                                       dir.File("pairs.txt")));
  ASSERT_EQ(back.exit_code, 0) << back.output;
}

TEST(HostileInput, ARawMatchesBlockWithoutMatchLinesIsAPairWithZeroMatches) {
  TempDir dir;
  fs::create_directories(dir.File("images"));
  for (const char* name : {"a.pgm", "b.pgm", "c.pgm"}) {
    WritePgm(dir.File(std::string("images/") + name), 64, 48, [](int x, int y) { return (x * 5 + y * 3) % 256; });
  }
  std::ofstream(dir.File("m.txt")) << "a.pgm b.pgm\nb.pgm c.pgm\n10 10 12 12 0.9\n20 20 22 22 0.8\n";
  const auto r = RunCommand(Cgmatch("import-matches --database_path " + dir.File("db.db") + " --image_path " +
                                    dir.File("images") + " --matches_path " + dir.File("m.txt")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kOpenExisting);
  EXPECT_EQ(db.ReadMatchedPairs().size(), 2u);
  EXPECT_TRUE(db.ReadMatches(db.FindImage("a.pgm")->image_id, db.FindImage("b.pgm")->image_id).empty());
  EXPECT_EQ(db.ReadMatches(db.FindImage("b.pgm")->image_id, db.FindImage("c.pgm")->image_id).size(), 2u);
}

struct ModelCase {
  const char* what;
  std::string cameras;  // cameras.txt, or cameras.bin when `binary`.
  bool binary;
};

TEST(HostileInput, MalformedReferenceModelsAreOneLineErrorsInEveryCommand) {
  const std::string images = "1 1 0 0 0 0 0 0 1 a.png\n\n2 1 0 0 0 1 0 0 1 b.png\n\n";
  std::string half_bin;  // Half of a valid cameras.bin: COLMAP read a focal of 1e-322.
  {
    std::string full;
    auto put = [&](const void* p, size_t n) { full.append(static_cast<const char*>(p), n); };
    const uint64_t n = 1, w = 640, h = 480;
    const uint32_t id = 1;
    const int32_t model = 1;
    put(&n, 8), put(&id, 4), put(&model, 4), put(&w, 8), put(&h, 8);
    for (double p : {500.0, 500.0, 320.0, 240.0}) put(&p, 8);
    half_bin = full.substr(0, full.size() / 2);
  }
  const std::vector<ModelCase> cases = {
      {"unknown camera model 'PINHOL'", "1 PINHOL 640 480 500 500 320 240\n", false},
      {"takes 4 parameters, got 3", "1 PINHOLE 640 480 500 500 320\n", false},
      {"focal length", "1 PINHOLE 640 480 -1e30 500 320 240\n", false},
      {"cameras.bin: at byte", half_bin, true},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    TempDir dir;
    const std::string model = dir.File("model");
    fs::create_directories(model);
    const std::string ext = c.binary ? ".bin" : ".txt";
    std::ofstream(model + "/cameras" + ext, std::ios::binary) << c.cameras;
    if (c.binary) {
      std::ofstream(model + "/images.bin", std::ios::binary) << std::string(8, '\0');
      std::ofstream(model + "/points3D.bin", std::ios::binary) << std::string(8, '\0');
    } else {
      std::ofstream(model + "/images.txt") << images;
      std::ofstream(model + "/points3D.txt") << "";
    }
    ExpectOneLineError(RunCommand(Cgmatch("pairs covisibility --reference_path " + model + " --output_path " +
                                          dir.File("pairs.txt"))),
                       c.what);
    EXPECT_FALSE(fs::exists(dir.File("pairs.txt")));
    ExpectOneLineError(
        RunCommand(Cgmatch("database create --database_path " + dir.File("db.db") + " --reference_path " + model)),
        c.what);
    EXPECT_FALSE(fs::exists(dir.File("db.db")));
    // A valid query list, so that localize gets as far as the model.
    std::ofstream(dir.File("q.txt")) << "q.png PINHOLE 640 480 500 500 320 240\n";
    std::ofstream(dir.File("p.txt")) << "q.png a.png\n";
    ExpectOneLineError(RunCommand(Cgmatch("localize --reference_path " + model + " --queries " + dir.File("q.txt") +
                                          " --pairs " + dir.File("p.txt") + " --image_path " + dir.path().string() +
                                          " --output_path " + dir.File("poses.txt"))),
                       c.what);
  }
}

TEST(HostileInput, AbsurdQueryIntrinsicsAreRejectedBeforeColmapSeesThem) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  TempDir dir;
  const std::string model = shared_dir + "/colmap_gt_model";
  for (const char* focal : {"-1e30 500", "500 -1e30", "1e30 1e30", "0 500"}) {
    std::ofstream(dir.File("q.txt")) << "templeSR0001.png PINHOLE 640 480 " << focal << " 320 240\n";
    std::ofstream(dir.File("p.txt")) << "templeSR0001.png templeSR0002.png\n";
    ExpectOneLineError(RunCommand(Cgmatch("localize --reference_path " + model + " --queries " + dir.File("q.txt") +
                                          " --pairs " + dir.File("p.txt") + " --image_path " + shared_dir +
                                          "/images --output_path " + dir.File("poses.txt"))),
                       dir.File("q.txt") + ":1: query 'templeSR0001.png': focal length");
  }
}

TEST(HostileInput, UsageErrorsAreOneLineAndExitCodeOne) {
  ExpectOneLineError(RunCommand(Cgmatch("match")), "--image_path is required");
  ExpectOneLineError(RunCommand(Cgmatch("match --image_path /nonexistent --pairs /nonexistent")),
                     "--database_path is required (or --shard with --output)");
  ExpectOneLineError(RunCommand(Cgmatch("")), "subcommand");
  ExpectOneLineError(RunCommand(Cgmatch("pairs exhaustive --output_path x --no_such_flag")), "no_such_flag");
  ExpectOneLineError(RunCommand(Cgmatch("import-matches --database_path x.db --cell_size abc")), "cell_size");
}

TEST(HostileInput, AFolderAsPairsFileIsAnErrorAndLeavesNoDatabase) {
  TempDir dir;
  fs::create_directories(dir.File("images"));
  WritePgm(dir.File("images/a.pgm"), 64, 48, [](int x, int) { return x; });
  const std::string db = dir.File("db.db");
  ExpectOneLineError(RunCommand(Cgmatch("match --database_path " + db + " --image_path " + dir.File("images") +
                                        " --pairs " + dir.File("images") + " --config cgmatch_tiny")),
                     "is a folder, not a pairs file");
  EXPECT_FALSE(fs::exists(db));
  std::ofstream(dir.File("m.txt")) << "a.pgm ghost.pgm\n";
  ExpectOneLineError(RunCommand(Cgmatch("import-matches --database_path " + db + " --image_path " + dir.File("images") +
                                        " --matches_path " + dir.File("m.txt"))),
                     "ghost.pgm");
  EXPECT_FALSE(fs::exists(db));  // Failed runs leave no empty database behind.
}

TEST(HostileInput, SymlinkedImagesKeepTheirOwnNames) {
  TempDir dir;
  fs::create_directories(dir.File("images"));
  fs::create_directories(dir.File("store"));
  WritePgm(dir.File("store/real.pgm"), 64, 48, [](int x, int y) { return (x * y) % 256; });
  WritePgm(dir.File("images/b.pgm"), 64, 48, [](int x, int y) { return (x + y) % 256; });
  fs::create_symlink(dir.File("store/real.pgm"), dir.File("images/link1.pgm"));
  fs::create_symlink(dir.File("store/real.pgm"), dir.File("images/link2.pgm"));
  const std::string db = dir.File("db.db");
  const auto r = RunCommand(Cgmatch("database create --database_path " + db + " --image_path " + dir.File("images") + "/"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  {
    ColmapDatabase database(db, ColmapDatabase::Mode::kOpenExisting);
    std::vector<std::string> names;
    for (const auto& image : database.ReadImages()) names.push_back(image.name);
    std::sort(names.begin(), names.end());
    EXPECT_EQ(names, (std::vector<std::string>{"b.pgm", "link1.pgm", "link2.pgm"}));
  }
  std::ofstream(dir.File("m.txt")) << "link1.pgm link2.pgm\n10 10 10 10 1\nlink1.pgm b.pgm\n5 5 6 6 1\n";
  const auto import = RunCommand(Cgmatch("import-matches --database_path " + db + " --image_path " + dir.File("images") +
                                         " --matches_path " + dir.File("m.txt")));
  EXPECT_EQ(import.exit_code, 0) << import.output;
}

TEST(HostileInput, NamesThatPairsFilesCannotHoldAreRefusedWhereImagesEnter) {
  TempDir dir;
  fs::create_directories(dir.File("images"));
  WritePgm(dir.File("images/my photo.pgm"), 64, 48, [](int x, int) { return x; });
  WritePgm(dir.File("images/ok#1.pgm"), 64, 48, [](int x, int) { return x; });
  const std::string db = dir.File("db.db");
  ExpectOneLineError(RunCommand(Cgmatch("database create --database_path " + db + " --image_path " + dir.File("images"))),
                     "my photo.pgm: the image name contains whitespace");
  const auto r = RunCommand(Cgmatch("database create --database_path " + db + " --image_path " + dir.File("images") +
                                    " --skip_bad_images"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ColmapDatabase database(db, ColmapDatabase::Mode::kOpenExisting);
  ASSERT_EQ(database.ReadImages().size(), 1u);
  EXPECT_EQ(database.ReadImages()[0].name, "ok#1.pgm");  // '#' inside a name is fine.
  const auto pairs = RunCommand(Cgmatch("pairs exhaustive --database_path " + db + " --output_path " + dir.File("p.txt")));
  EXPECT_EQ(pairs.exit_code, 0) << pairs.output;
}

TEST(HostileInput, OddImageFilesGetTheSameVerdictFromEveryCommand) {
  CGMATCH_REQUIRE_SHARED("train_photos/opencv_samples_photos");
  TempDir dir;
  fs::create_directories(dir.File("images"));
  WritePgm(dir.File("images/good.pgm"), 320, 240, [](int x, int y) { return (x * 3 + y * 5) % 256; });
  WritePng(dir.File("images/rgb16.png"), 32, 24, 16, 2, true);
  WritePng(dir.File("images/huge.png"), 60000, 60000, 8, 0, false);
  {
    std::ifstream in(shared_dir + "/fruits.jpg", std::ios::binary);
    const std::string jpeg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(dir.File("images/half.jpg"), std::ios::binary) << jpeg.substr(0, jpeg.size() / 2);
  }
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"rgb16.png", "16-bit or float channels"}, {"huge.png", "over the limit"}, {"half.jpg", "truncated JPEG"}};
  for (const auto& [name, why] : cases) {
    SCOPED_TRACE(name);
    TempDir one;
    fs::create_directories(one.File("images"));
    fs::copy_file(dir.File("images/" + name), one.File("images/" + name));
    ExpectOneLineError(
        RunCommand(Cgmatch("database create --database_path " + one.File("db.db") + " --image_path " + one.File("images"))),
        why);
    ExpectOneLineError(RunCommand(Cgmatch("match-pair " + dir.File("images/good.pgm") + " " + dir.File("images/" + name) +
                                          " --config cgmatch_tiny --output " + one.File("m.txt"))),
                       why);
    EXPECT_FALSE(fs::exists(one.File("m.txt")));
  }
}

// A full disk, simulated by a file-size limit (the same failed write calls; SIGXFSZ is
// ignored so that the writes fail instead of killing the process).
std::string Limited(const std::string& command, int kilobytes) {
  return "sh -c 'trap \"\" XFSZ; ulimit -f " + std::to_string(kilobytes) + "; exec " + command + "'";
}

TEST(HostileInput, AFullDiskIsAnErrorAndLeavesNoHalfFile) {
  TempDir dir;
  const std::string db = testing::ImportedExample(dir.path().string(), 6);
  ASSERT_FALSE(::testing::Test::HasFailure());
  // export-hloc: exit 139 and half h5 files before.
  auto r = RunCommand(Limited(Cgmatch("export-hloc --database_path " + db + " --output_path " + dir.File("hloc")), 8));
  ExpectOneLineError(r, "hloc/");
  EXPECT_FALSE(fs::exists(dir.File("hloc/features.h5")));
  EXPECT_FALSE(fs::exists(dir.File("hloc/matches.h5")));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.File("hloc")), {}), 0);
  ASSERT_EQ(RunCommand(Cgmatch("export-hloc --database_path " + db + " --output_path " + dir.File("hloc"))).exit_code, 0);
  // match-pair --output: exit 0 with a truncated file before.
  r = RunCommand(Limited(Cgmatch("match-pair " + dir.File("ex/images/view_00.png") + " " + dir.File("ex/images/view_01.png") +
                                 " --config cgmatch_tiny --match_threshold 0 --output " + dir.File("m.txt")),
                         4));
  ExpectOneLineError(r, dir.File("m.txt") + ": write error");
  EXPECT_FALSE(fs::exists(dir.File("m.txt")));
  // import-matches into a new database: SQLite's error, one line, and no database left.
  r = RunCommand(Limited(Cgmatch("import-matches --database_path " + dir.File("full.db") + " --image_path " +
                                 dir.File("ex/images") + " --matches_path " + dir.File("ex/matches.txt")),
                         40));
  ExpectOneLineError(r, dir.File("full.db") + ": ");
  EXPECT_FALSE(fs::exists(dir.File("full.db")));
}

}  // namespace
}  // namespace cgmatch
