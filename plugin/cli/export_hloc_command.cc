#include <cstdio>

#include "db_io/hloc_export.h"
#include "plugin/cli/commands.h"

namespace cgmatch {

void RegisterExportHlocCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("export-hloc", "Write hloc features.h5 and matches.h5 from a COLMAP database");
  auto database_path = std::make_shared<std::string>();
  auto output_path = std::make_shared<std::string>();
  cmd->add_option("--database_path", *database_path, "COLMAP database")->required();
  cmd->add_option("--output_path", *output_path, "Folder for features.h5 and matches.h5")->required();
  cmd->callback([=] {
    const HlocExportResult r = ExportHloc(*database_path, *output_path);
    std::printf("%s: %zu images\n%s: %zu pairs\n", r.features_path.c_str(), r.num_images, r.matches_path.c_str(),
                r.num_pairs);
  });
}

}  // namespace cgmatch
