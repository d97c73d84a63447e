// Where the raw matches of a pair come from: the network, a text file, hloc files. The
// import job only sees this interface, so the database layer is tested without a network.
#pragma once

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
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
  // Where match `index` of the pair last loaded came from, for errors ("matches.txt:57");
  // empty when the source has no such place (the network).
  virtual std::string Where(const ImagePair& /*pair*/, size_t /*index*/) const { return ""; }
};

// Raw matches that arrive in an order of the producer's choosing: pairs matched elsewhere and
// in parallel (the MPI ranks of plugin/mpi_match.h). The import job tells it which pairs it
// still needs; its result does not depend on the order of arrival.
class MatchStream {
 public:
  struct Arrival {
    size_t pair = 0;                     // Index into the job's pairs.
    std::vector<RawMatch> matches;
    std::optional<std::string> failure;  // The text of the pair's PairSourceError.
  };
  virtual ~MatchStream() = default;
  // Called once: the job's pairs, and the indices of those still to do in the order the job
  // would take them (db_io/pair_order.h).
  virtual void Begin(const std::vector<ImagePair>& pairs, const std::vector<size_t>& pending) = 0;
  // One of the pending pairs; each exactly once.
  virtual Arrival Next() = 0;
};

}  // namespace cgmatch
