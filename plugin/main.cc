// The `cgmatch` command line: parses flags, runs one subcommand, and turns any error
// into one line on stderr and a non-zero exit code.
#include <malloc.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <exception>

#include "plugin/commands.h"

int main(int argc, char** argv) {
  // The matcher allocates and frees tensors of ~100 MB per pair. glibc serves those with
  // fresh mmap()s whose page faults cost more than the arithmetic on this kind of machine
  // (3-10x on exp/softmax, measured: README "Performance"); keep them on the heap for reuse.
  // CGMATCH_DEFAULT_MALLOC=1 keeps glibc's defaults (to measure the trade: time vs. RSS).
  const char* keep_default = std::getenv("CGMATCH_DEFAULT_MALLOC");
  if (!keep_default || std::string(keep_default) != "1") {
    mallopt(M_MMAP_MAX, 0);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    // One arena: a thread's own arena grows in heaps of at most 64 MB, so without mmap the
    // training replicas' threads (`pairs_per_step` > 1) kept re-faulting fresh memory
    // (step 997 -> 744 ms for two pairs, measured with `cgmatch bench --train_config`).
    mallopt(M_ARENA_MAX, 1);
  }
  CLI::App app{"cgmatch: semi-dense matching into COLMAP databases and hloc files"};
  app.require_subcommand(1);
  cgmatch::RegisterVersionCommand(app);
  cgmatch::RegisterDatabaseCommands(app);
  cgmatch::RegisterPairsCommand(app);
  cgmatch::RegisterImportMatchesCommand(app);
  cgmatch::RegisterExportHlocCommand(app);
  cgmatch::RegisterExampleCommand(app);
  cgmatch::RegisterDemoCommand(app);
  cgmatch::RegisterMatchCommands(app);
  cgmatch::RegisterBenchCommand(app);
  cgmatch::RegisterSfmCommands(app);
  cgmatch::RegisterLocalizeCommand(app);
  cgmatch::RegisterTrainCommand(app);
  cgmatch::RegisterEvaluateCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cgmatch: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
