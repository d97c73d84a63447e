// `cgmatch bench-job`: a synthetic job of N images and their covisibility pairs
// (localization/synthetic/synthetic_job.h) through the pipeline with a cheap stand-in for the network:
// what cgmatch itself costs on a large job — the import, the database, and under `mpirun`
// the ranks — in time, peak memory, database size and the most pairs held staged.
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "localization/synthetic/synthetic_job.h"
#include "matcher/process_memory.h"
#include "plugin/cli/commands.h"
#include "plugin/cli/match_job_flags.h"  // PrintStats
#include "plugin/mpi_match.h"
#include "plugin/pipeline.h"
#include "plugin/refinement_evidence.h"

namespace cgmatch {
namespace {

struct BenchJobFlags {
  std::string database_path;
  SyntheticJobOptions job;
  bool ordered = false;
  bool refine_keypoints = false;
  double refine_epipolar_px = kDefaultRefineEpipolarPx;
};

void PrintFigures(const BenchJobFlags& flags, const SyntheticJob& job, const MatchImagesResult& result, double seconds,
                  int ranks) {
  const double raw = static_cast<double>(job.pairs.size() * flags.job.matches_per_pair);
  std::printf("job: %zu images, %zu pairs (%s), %.0f raw matches, %d rank%s\n", job.names.size(), job.pairs.size(),
              flags.job.shuffle_pairs ? "shuffled" : "in line order", raw, ranks, ranks == 1 ? "" : "s");
  PrintStats(result.stats);
  std::printf("time: %.1f s, %.0f pairs/s, %.2f M raw matches/s\n", seconds, job.pairs.size() / seconds,
              raw / seconds / 1e6);
  std::printf("peak RSS (rank 0): %.0f MB\n", PeakRssMegabytes());
  std::printf("database: %.0f MB\n", static_cast<double>(std::filesystem::file_size(flags.database_path)) / (1 << 20));
  std::printf("most staged: %zu pairs, %.1f MB of raw matches\n", result.stats.most_staged_pairs,
              static_cast<double>(result.stats.most_staged_bytes) / (1 << 20));
}

void RunBenchJob(BenchJobFlags flags) {
  flags.job.shuffle_pairs = !flags.ordered;
  const SyntheticJob job = MakeSyntheticJob(flags.job);
  SyntheticMatchSource source(flags.job);
  const auto start = std::chrono::steady_clock::now();
  const auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  // The writer puts the images in first, as `database create` would (the stand-in has no
  // files); under MPI that is rank 0, whose errors then stop every rank cleanly.
  const auto with_images = [&](bool writer) {
    if (writer) {
      if (std::filesystem::exists(flags.database_path)) {
        throw std::invalid_argument(flags.database_path + " exists: the benchmark writes a new database");
      }
      ColmapDatabase db(flags.database_path, ColmapDatabase::Mode::kCreateIfMissing);
      AddSyntheticImages(&db, job, flags.job);
    }
    MatchImagesOptions options;
    options.database_path = flags.database_path;
    options.pairs = job.pairs;
    options.matches = &source;
    options.job.refine_keypoints = flags.refine_keypoints;
    options.job.refinement.evidence = RefinementEvidence(flags.refine_epipolar_px);
    return options;
  };
  if (LaunchedByMpiLauncher()) {
    const MpiRanks ranks;
    const RankMatchResult result = MatchImagesOnRanks(ranks, [&] { return with_images(ranks.rank() == 0); });
    if (ranks.rank() != 0) {
      if (result.stopped) throw FailedQuietly{};
      return;
    }
    PrintFigures(flags, job, result.job, seconds(), ranks.size());
    return;
  }
  const MatchImagesResult result = MatchImagesIntoDatabase(with_images(true));
  PrintFigures(flags, job, result, seconds(), 1);
}

}  // namespace

void RegisterBenchJobCommand(CLI::App& app) {
  auto flags = std::make_shared<BenchJobFlags>();
  auto* cmd = app.add_subcommand("bench-job",
                                 "A synthetic job (cameras on a line, covisibility pairs, raw matches with noise and "
                                 "outliers) through the import with a stand-in for the network; works under mpirun");
  cmd->add_option("--database_path", flags->database_path, "New database to write")->required();
  cmd->add_option("--num_images", flags->job.num_images, "Images")->capture_default_str();
  cmd->add_option("--neighbours", flags->job.neighbours, "Pairs per image")->capture_default_str();
  cmd->add_option("--matches_per_pair", flags->job.matches_per_pair, "Raw matches per pair")->capture_default_str();
  cmd->add_option("--outlier_ratio", flags->job.outlier_ratio, "Fraction of the matches that are outliers")->capture_default_str();
  cmd->add_option("--noise_px", flags->job.noise_px, "Inliers' pixel noise (std)")->capture_default_str();
  cmd->add_option("--seed", flags->job.seed, "Random seed")->capture_default_str();
  cmd->add_flag("--ordered", flags->ordered, "Pairs in line order instead of shuffled");
  auto* refine = cmd->add_flag("--refine_keypoints", flags->refine_keypoints, "The job with --refine_keypoints (its cost)");
  cmd->add_option("--refine_epipolar_px", flags->refine_epipolar_px,
                  "As match's (0: every raw match is evidence, without the epipolar filter's cost)")
      ->capture_default_str()
      ->needs(refine);
  cmd->callback([=] { RunBenchJob(*flags); });
}

}  // namespace cgmatch
