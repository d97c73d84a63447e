// Where the raw matches of a pair come from: the network, a text file, hloc files. The
// import job only sees this interface, so the database layer is tested without a network.
#pragma once

#include <stdexcept>
#include <vector>

#include "db_io/pairs.h"
#include "db_io/quantizer.h"

namespace cgmatch {

// A pair whose matches cannot be produced (missing/corrupt image, pair absent from a
// file). The job reports it and, by option, skips the pair or stops.
class PairSourceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class MatchSource {
 public:
  virtual ~MatchSource() = default;
  // Matches of pair.name0 -> pair.name1 in pixels of the original images (RawMatch: hloc's
  // convention).
  virtual std::vector<RawMatch> Load(const ImagePair& pair) = 0;
};

}  // namespace cgmatch
