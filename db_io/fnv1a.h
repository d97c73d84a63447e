// FNV-1a, 64 bits: the one hash behind cgmatch's fingerprints (a job's pairs and options, a
// scorer's weights, a synthetic pair's seed). Its offset basis is 1469598103934665603, not
// FNV's 14695981039346656037: the first fingerprint was written with the last digit lost, and
// fingerprints stored in databases depend on these bits, so it stays. (Not for interchange
// with other FNV-1a implementations.)
#pragma once

#include <cstdint>
#include <string_view>

namespace cgmatch {

constexpr uint64_t kFnv1aOffset = 1469598103934665603ull;

// `hash` continues an earlier hash (its default starts one).
inline uint64_t Fnv1a(std::string_view bytes, uint64_t hash = kFnv1aOffset) {
  for (unsigned char c : bytes) hash = (hash ^ c) * 1099511628211ull;
  return hash;
}

}  // namespace cgmatch
