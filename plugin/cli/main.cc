// The `cgmatch` executable (plugin/cli/cli_main.h).
#include "plugin/cli/cli_main.h"

int main(int argc, char** argv) { return cgmatch::RunCommandLine(argc, argv); }
