// `cgmatch` for the crash-and-resume tests: the real command line, which SIGKILLs itself
// after CGMATCH_TEST_KILL_AFTER_PAIRS=N "matching" progress calls — an exact point to stop
// at, with no cleanup code running. Under mpirun, CGMATCH_TEST_KILL_RANK=R limits that to
// rank R. The production binary has no such switch.
#include <signal.h>

#include <cstdlib>

#include "plugin/cli/cli_main.h"
#include "plugin/cli/cli_progress.h"
#include "plugin/mpi_match.h"

int main(int argc, char** argv) {
  const char* only_rank = std::getenv("CGMATCH_TEST_KILL_RANK");
  const char* env = std::getenv("CGMATCH_TEST_KILL_AFTER_PAIRS");
  if (env && (!only_rank || std::atoi(only_rank) == cgmatch::LauncherRank())) {
    const long kill_after = std::atol(env);
    cgmatch::CliProgress::SetMatchingHook([kill_after](long calls) {
      if (calls == kill_after) raise(SIGKILL);
    });
  }
  return cgmatch::RunCommandLine(argc, argv);
}
