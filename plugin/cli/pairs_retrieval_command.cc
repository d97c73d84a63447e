// `cgmatch pairs retrieval`: hloc's pairs_from_retrieval with cgmatch's own global descriptors
// (plugin/retrieval_step.h) or the user's (--global_features).
#include <cstdio>
#include <memory>

#include "db_io/colmap_database.h"
#include "db_io/hloc_files.h"
#include "db_io/pairs.h"
#include "db_io/query_list.h"
#include "db_io/retrieval_pairs.h"
#include "localization/image_files.h"
#include "plugin/cli/cli_progress.h"
#include "plugin/cli/commands.h"
#include "plugin/cli/matcher_flags.h"
#include "plugin/retrieval_step.h"
#include "plugin/cli/summary_stream.h"

namespace cgmatch {
namespace {

struct RetrievalFlags {
  std::string database_path, db_list, query_list, output_path, descriptor = "vlad";
  std::vector<std::string> db_prefix, query_prefix;
  RetrievalOptions options;
};

void RunRetrieval(RetrievalFlags flags) {
  RetrievalOptions& options = flags.options;
  options.method = RetrievalMethodFromString(flags.descriptor);
  // hloc's names_all: every image under --image_path, else every image of --global_features.
  const std::vector<std::string> all =
      !options.image_path.empty()
          ? ListImages(options.image_path)
          : HlocGlobalFeaturesFile(options.global_features, HlocGlobalFeaturesFile::Mode::kRead).Names();
  std::vector<std::string> db_list;
  if (!flags.database_path.empty()) {
    const ColmapDatabase db(flags.database_path, ColmapDatabase::Mode::kOpenExisting);
    for (const auto& image : db.ReadImages()) db_list.push_back(image.name);
    std::sort(db_list.begin(), db_list.end());
    if (db_list.empty()) throw std::invalid_argument(flags.database_path + ": the database has no images");
  } else if (!flags.db_list.empty()) {
    db_list = ReadNameList(flags.db_list);
  }
  options.database_images = SelectRetrievalNames(all, flags.db_prefix, db_list, "database");
  const std::vector<std::string> query_list =
      flags.query_list.empty() ? std::vector<std::string>{} : ReadNameList(flags.query_list);
  options.query_images = SelectRetrievalNames(all, flags.query_prefix, query_list, "query");
  if (options.descriptors_path.empty() && options.global_features.empty()) {
    // Kept beside the collection's database, else beside the pairs file, so that a second run
    // (more queries, another K) costs only the search.
    options.descriptors_path = !flags.database_path.empty() ? flags.database_path
                               : flags.output_path != "-"   ? flags.output_path + ".descriptors.db"
                                                            : "";
  }
  options.matcher = ResolveMatcherOptions(options.matcher);
  CliProgress progress;
  const RetrievalResult result = RetrieveImagePairs(options, progress.Callbacks());
  progress.Finish();
  WritePairsFile(flags.output_path, result.pairs);
  std::FILE* out = SummaryStream(flags.output_path);
  std::fprintf(out, "descriptors: %s (%d dimensions)\n", result.extractor.c_str(), result.dimension);  // 0: the tree
  const auto per = [](double ms, size_t n) { return n ? ms / static_cast<double>(n) : 0.0; };
  std::fprintf(out, "computed %zu (%.1f ms per image), reused %zu; codebook %.0f ms; search %.1f ms per query\n",
               result.num_computed, per(result.descriptor_ms, result.num_computed), result.num_reused,
               result.codebook_ms, per(result.search_ms, options.query_images.size()));
  std::fprintf(out, "%s: %zu pairs for %zu queries among %zu database images\n", flags.output_path.c_str(),
               result.pairs.size(), options.query_images.size(), options.database_images.size());
}

}  // namespace

void RegisterPairsRetrievalCommand(CLI::App* pairs) {
  auto flags = std::make_shared<RetrievalFlags>();
  RetrievalOptions& o = flags->options;
  auto* cmd = pairs->add_subcommand(
      "retrieval", "For each query, the most similar database images by a global descriptor (hloc's pairs_from_retrieval)");
  cmd->add_option("--image_path", o.image_path, "Image root (names relative to it)");
  cmd->add_option("--output_path", flags->output_path, "Pairs file to write: query, database image; best first")
      ->required();
  cmd->add_option("--num_matched", o.num_matched, "Database images per query")->required();
  auto* db = cmd->add_option("--database_path", flags->database_path, "The database images: those of this database");
  auto* db_list = cmd->add_option("--db_list", flags->db_list, "The database images: this list (first field per line)");
  auto* db_prefix = cmd->add_option("--db_prefix", flags->db_prefix, "The database images: the names with these prefixes");
  db->excludes(db_list)->excludes(db_prefix);
  db_list->excludes(db_prefix);
  auto* query_list = cmd->add_option("--query_list,--queries", flags->query_list,
                                     "The queries: this list (a plain list or a query list with intrinsics)");
  auto* query_prefix =
      cmd->add_option("--query_prefix", flags->query_prefix, "The queries: the names with these prefixes");
  query_list->excludes(query_prefix);
  cmd->add_option("--descriptor", flags->descriptor, "vlad (the coarse features over a codebook learned from "
                  "the database images), gem, or vocab_tree (COLMAP's vocabulary tree over COLMAP's SIFT)")
      ->check(CLI::IsMember({"vlad", "gem", "vocab_tree"}))->capture_default_str();
  cmd->add_option("--vocab_tree_path", o.vocab_tree.tree_path, "vocab_tree: COLMAP tree file to use, or to write the "
                  "built one to (default: beside the descriptors, reused)");
  cmd->add_option("--num_visual_words", o.vocab_tree.num_visual_words, "vocab_tree: words of a tree built from the "
                  "database images")->check(CLI::Range(2, 1 << 24))->capture_default_str();
  cmd->add_option("--num_words", o.num_words, "VLAD codebook size")->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_option("--descriptor_resize_max", o.resize_max, "Longest side the network sees for a descriptor")
      ->check(CLI::Range(32, 8192))->capture_default_str();
  cmd->add_option("--descriptors_path", o.descriptors_path,
                  "SQLite file keeping the descriptors (default: --database_path, else OUTPUT.descriptors.db)");
  cmd->add_flag("--overwrite", o.overwrite, "Replace stored descriptors of another extractor instead of refusing");
  cmd->add_option("--global_features", o.global_features,
                  "Read every image's descriptor from this hloc global-feats.h5 (NetVLAD etc.) instead of computing");
  cmd->add_option("--export_global_features", o.export_global_features,
                  "Also write the descriptors in hloc's global-feats.h5 layout");
  AddMatcherFlags(cmd, &o.matcher);
  cmd->callback([flags] { RunRetrieval(*flags); });
}

}  // namespace cgmatch
