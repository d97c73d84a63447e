#include "plugin/cli/cli_main.h"

#include <malloc.h>

#include <csignal>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <exception>

#include <c10/util/Exception.h>

#include "localization/colmap_logging.h"
#include "plugin/cli/commands.h"
#include "plugin/cli/finite_numbers.h"
#include "plugin/mpi_match.h"

namespace {

// Errors are one line: newlines inside a message (torch's, HDF5's) become "; ".
std::string OneLine(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  std::string line;
  for (char c : text) {
    if (c == '\n') {
      line += "; ";
    } else {
      line += c;
    }
  }
  return line;
}

}  // namespace

namespace cgmatch {

int RunCommandLine(int argc, char** argv) {
  // The matcher allocates and frees tensors of ~100 MB per pair. glibc serves those with
  // fresh mmap()s whose page faults cost more than the arithmetic on this kind of machine
  // (3-10x on exp/softmax, measured: docs/speed.md); keep them on the heap for reuse.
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
  // A reader that goes away (a FIFO, `| head`) makes a write fail with EPIPE, reported as
  // a write error naming the output, instead of killing the process silently.
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App app{"cgmatch: semi-dense matching into COLMAP databases and hloc files"};
  app.require_subcommand(1);
  RegisterVersionCommand(app);
  RegisterDatabaseCommands(app);
  RegisterPairsCommand(app);
  RegisterImportMatchesCommand(app);
  RegisterExportHlocCommand(app);
  RegisterExampleCommand(app);
  RegisterDemoCommand(app);
  RegisterMatchCommands(app);
  RegisterBenchCommand(app);
  RegisterBenchJobCommand(app);
  RegisterSfmCommands(app);
  RegisterReconstructCommand(app);
  RegisterLocalizeCommand(app);
  RegisterTrainCommand(app);
  RegisterEvaluateCommands(app);
  RequireFiniteNumbers(app);
  InstallColmapLogging();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const FailedQuietly&) {  // An MPI rank whose job rank 0 reports.
    return 1;
  } catch (const CLI::ParseError& e) {
    // CLI11 would print two lines and exit with its own codes (105, 106, 109, ...).
    if (LauncherRank() == 0) std::fprintf(stderr, "cgmatch: error: %s (see cgmatch --help)\n", e.what());
    return 1;
  } catch (const c10::Error& e) {
    // A libtorch error's what() carries a C++ stack trace; the user needs the message.
    if (LauncherRank() == 0) std::fprintf(stderr, "cgmatch: error: %s\n", OneLine(e.what_without_backtrace()).c_str());
    return 1;
  } catch (const std::exception& e) {
    if (LauncherRank() == 0) std::fprintf(stderr, "cgmatch: error: %s\n", OneLine(e.what()).c_str());
    return 1;
  }
  return 0;
}

}  // namespace cgmatch
