#include "plugin/match_pair_step.h"

#include "db_io/hloc_files.h"
#include "db_io/points.h"
#include "db_io/raw_matches_text.h"
#include "db_io/text_fields.h"
#include "plugin/image_loading.h"

namespace cgmatch {

MatchPairResult MatchImagePair(const MatchPairOptions& options, const StepCallbacks& callbacks) {
  // The raw-matches file names the pair by the paths given: refuse what it cannot hold
  // before the network runs.
  CheckNameForTextFormats(options.image0, options.output);
  CheckNameForTextFormats(options.image1, options.output);
  MatcherOptions matcher_options = WithShippedWeights(options.matcher, callbacks);
  matcher_options.confidence_maps = options.confidence_maps;
  const Matcher matcher(matcher_options);
  MatchPairResult result;
  result.matcher = matcher.Describe();
  result.image0 = LoadGrayImage(options.image0);
  result.image1 = LoadGrayImage(options.image1);
  const auto features0 = matcher.Extract(result.image0), features1 = matcher.Extract(result.image1);
  result.matches = matcher.Match(*features0, *features1);
  const MatchResult& m = result.matches;
  PairMatches block{{options.image0, options.image1}, {}};
  for (size_t i = 0; i < m.scores.size(); ++i) {
    block.matches.push_back(
        RawMatchFromColmap(m.keypoints0[i].x, m.keypoints0[i].y, m.keypoints1[i].x, m.keypoints1[i].y, m.scores[i]));
  }
  WriteRawMatchesText(options.output, {block});
  if (!options.confidence_output.empty()) {
    // The maps the attention uses (the same call on the same features), and the pair's score.
    const CovisibilityResult c = matcher.Covisibility(*features0, *features1);
    const GrayImage& a = result.image0;
    const GrayImage& b = result.image1;
    ConfidenceMapsFile maps(options.confidence_output, ConfidenceMapsFile::Mode::kWrite);
    maps.Write(options.image0, options.image1,
               {{c.confidence0.width, c.confidence0.height, c.confidence0.values, a.width, a.height},
                {c.confidence1.width, c.confidence1.height, c.confidence1.values, b.width, b.height},
                c.score});
    maps.Commit();
  }
  return result;
}

}  // namespace cgmatch
