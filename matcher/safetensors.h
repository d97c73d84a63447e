// The safetensors format (an 8-byte little-endian header length, a JSON header of
// {name: {dtype, shape, data_offsets}}, then the raw little-endian tensor bytes), read
// and written without libtorch. Nothing in a file is trusted: header length, offsets,
// dtypes and shapes are all checked against each other and the file size.
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace cgmatch {

class SafetensorsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Dtype { kF32, kF16, kBF16, kI64 };
size_t DtypeSize(Dtype dtype);
const char* DtypeName(Dtype dtype);

struct RawTensor {
  Dtype dtype = Dtype::kF32;
  std::vector<int64_t> shape;
  std::vector<uint8_t> data;  // Little-endian, row-major.
  int64_t NumElements() const;
};

struct SafetensorsFile {
  std::map<std::string, RawTensor> tensors;
  std::map<std::string, std::string> metadata;
};

// Largest header accepted (the official format caps it at 100 MB).
constexpr uint64_t kMaxSafetensorsHeader = 100ull << 20;

SafetensorsFile ReadSafetensors(const std::string& path);
SafetensorsFile ParseSafetensors(const std::vector<uint8_t>& bytes, const std::string& source_name);
void WriteSafetensors(const std::string& path, const SafetensorsFile& file);

}  // namespace cgmatch
