// Each group of `cgmatch` subcommands registers itself on the application. Commands
// only map flags onto Options structs and call the rooms; they hold no algorithms.
#pragma once

#include <CLI/CLI.hpp>

namespace cgmatch {

void RegisterVersionCommand(CLI::App& app);
void RegisterDatabaseCommands(CLI::App& app);
void RegisterPairsCommand(CLI::App& app);
void RegisterImportMatchesCommand(CLI::App& app);
void RegisterExportHlocCommand(CLI::App& app);
void RegisterExampleCommand(CLI::App& app);
void RegisterDemoCommand(CLI::App& app);
void RegisterMatchCommands(CLI::App& app);
void RegisterBenchCommand(CLI::App& app);
void RegisterBenchJobCommand(CLI::App& app);
void RegisterSfmCommands(CLI::App& app);
void RegisterReconstructCommand(CLI::App& app);
void RegisterLocalizeCommand(CLI::App& app);
void RegisterTrainCommand(CLI::App& app);
void RegisterEvaluateCommands(CLI::App& app);
void RegisterMergeShardsCommand(CLI::App* database);  // `database merge-shards`, by RegisterDatabaseCommands.
void RegisterPairsRetrievalCommand(CLI::App* pairs);  // `pairs retrieval`, by RegisterPairsCommand.

// A command that failed where another process reports why (an MPI rank other than 0): exit
// code 1 and no line of its own.
struct FailedQuietly {};

}  // namespace cgmatch
