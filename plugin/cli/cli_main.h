// The `cgmatch` command line as a function: parses flags, runs one subcommand, and turns any
// error into one line on stderr and exit code 1. plugin/main.cc is the executable; the
// crash-and-resume tests link it into their own (tests/killable_main.cc).
#pragma once

namespace cgmatch {

int RunCommandLine(int argc, char** argv);

}  // namespace cgmatch
