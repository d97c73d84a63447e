#include "matcher/safetensors.h"

#include "db_io/atomic_file.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

namespace cgmatch {

size_t DtypeSize(Dtype dtype) {
  switch (dtype) {
    case Dtype::kF32:
      return 4;
    case Dtype::kF16:
    case Dtype::kBF16:
      return 2;
    case Dtype::kI64:
      return 8;
  }
  return 0;
}

const char* DtypeName(Dtype dtype) {
  switch (dtype) {
    case Dtype::kF32:
      return "F32";
    case Dtype::kF16:
      return "F16";
    case Dtype::kBF16:
      return "BF16";
    case Dtype::kI64:
      return "I64";
  }
  return "?";
}

int64_t RawTensor::NumElements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

namespace {

Dtype ParseDtype(const std::string& name, const std::string& where) {
  if (name == "F32") return Dtype::kF32;
  if (name == "F16") return Dtype::kF16;
  if (name == "BF16") return Dtype::kBF16;
  if (name == "I64") return Dtype::kI64;
  throw SafetensorsError(where + ": unsupported dtype '" + name + "' (F32, F16, BF16, I64)");
}

}  // namespace

SafetensorsFile ParseSafetensors(const std::vector<uint8_t>& bytes, const std::string& source) {
  if (bytes.size() < 8) throw SafetensorsError(source + ": truncated (no header length)");
  uint64_t header_len = 0;
  for (int i = 7; i >= 0; --i) header_len = (header_len << 8) | bytes[static_cast<size_t>(i)];
  if (header_len > kMaxSafetensorsHeader) {
    throw SafetensorsError(source + ": header length " + std::to_string(header_len) + " exceeds the 100 MB limit");
  }
  if (header_len > bytes.size() - 8) {
    throw SafetensorsError(source + ": header length " + std::to_string(header_len) + " runs past the end of the " +
                           std::to_string(bytes.size()) + "-byte file");
  }
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.begin() + 8, bytes.begin() + 8 + static_cast<std::ptrdiff_t>(header_len));
  } catch (const nlohmann::json::exception& e) {
    throw SafetensorsError(source + ": header is not valid JSON (" + e.what() + ")");
  }
  if (!header.is_object()) throw SafetensorsError(source + ": header is not a JSON object");
  const uint64_t data_size = bytes.size() - 8 - header_len;
  const uint8_t* data = bytes.data() + 8 + header_len;
  SafetensorsFile file;
  std::vector<std::pair<uint64_t, uint64_t>> ranges;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string where = source + ": tensor '" + it.key() + "'";
    if (it.key() == "__metadata__") {
      if (!it->is_object()) throw SafetensorsError(source + ": __metadata__ is not an object");
      for (auto m = it->begin(); m != it->end(); ++m) {
        if (!m->is_string()) throw SafetensorsError(source + ": metadata '" + m.key() + "' is not a string");
        file.metadata[m.key()] = m->get<std::string>();
      }
      continue;
    }
    const auto& entry = *it;
    if (!entry.is_object() || !entry.contains("dtype") || !entry.contains("shape") ||
        !entry.contains("data_offsets") || !entry["dtype"].is_string() || !entry["shape"].is_array() ||
        !entry["data_offsets"].is_array() || entry["data_offsets"].size() != 2) {
      throw SafetensorsError(where + ": needs dtype, shape and two data_offsets");
    }
    RawTensor tensor;
    tensor.dtype = ParseDtype(entry["dtype"].get<std::string>(), where);
    uint64_t elements = 1;
    for (const auto& d : entry["shape"]) {
      if (!d.is_number_unsigned()) throw SafetensorsError(where + ": shape entries must be non-negative integers");
      const uint64_t v = d.get<uint64_t>();
      if (v != 0 && elements > std::numeric_limits<uint64_t>::max() / 16 / v) {
        throw SafetensorsError(where + ": shape overflows");
      }
      elements *= v;
      tensor.shape.push_back(static_cast<int64_t>(v));
    }
    const auto& offsets = entry["data_offsets"];
    if (!offsets[0].is_number_unsigned() || !offsets[1].is_number_unsigned()) {
      throw SafetensorsError(where + ": data_offsets must be non-negative integers");
    }
    const uint64_t begin = offsets[0].get<uint64_t>(), end = offsets[1].get<uint64_t>();
    if (begin > end || end > data_size) {
      throw SafetensorsError(where + ": data_offsets [" + std::to_string(begin) + ", " + std::to_string(end) +
                             ") outside the " + std::to_string(data_size) + "-byte data section");
    }
    const uint64_t expected = elements * DtypeSize(tensor.dtype);
    if (end - begin != expected) {
      throw SafetensorsError(where + ": holds " + std::to_string(end - begin) + " bytes, its dtype and shape need " +
                             std::to_string(expected));
    }
    tensor.data.assign(data + begin, data + end);
    ranges.push_back({begin, end});
    file.tensors.emplace(it.key(), std::move(tensor));
  }
  std::sort(ranges.begin(), ranges.end());
  for (size_t i = 1; i < ranges.size(); ++i) {
    if (ranges[i].first < ranges[i - 1].second) throw SafetensorsError(source + ": tensors overlap in the data section");
  }
  return file;
}

SafetensorsFile ReadSafetensors(const std::string& path) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    throw SafetensorsError(path + ": is a folder, not a weights file (.safetensors)");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SafetensorsError(path + ": cannot open weights file");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return ParseSafetensors(bytes, path);
}

void WriteSafetensors(const std::string& path, const SafetensorsFile& file) {
  nlohmann::json header = nlohmann::json::object();
  if (!file.metadata.empty()) header["__metadata__"] = file.metadata;
  uint64_t offset = 0;
  for (const auto& [name, tensor] : file.tensors) {
    if (static_cast<uint64_t>(tensor.NumElements()) * DtypeSize(tensor.dtype) != tensor.data.size()) {
      throw SafetensorsError(path + ": tensor '" + name + "' has a data size that does not match its shape");
    }
    header[name] = {{"dtype", DtypeName(tensor.dtype)},
                    {"shape", tensor.shape},
                    {"data_offsets", {offset, offset + tensor.data.size()}}};
    offset += tensor.data.size();
  }
  std::string text = header.dump();
  while ((8 + text.size()) % 8 != 0) text.push_back(' ');  // Align the data section as the reference writer does.
  // Through the project's output writer: a regular file is replaced whole (temporary, fsync,
  // rename), a symlink's target is replaced and the link stays, a device or FIFO is written in
  // place; write errors name the file.
  try {
    AtomicFile out(path);
    uint8_t len[8];
    uint64_t n = text.size();
    for (int i = 0; i < 8; ++i) len[i] = static_cast<uint8_t>(n >> (8 * i));
    out.Write(len, sizeof(len));
    out.Write(text);
    for (const auto& [name, tensor] : file.tensors) out.Write(tensor.data.data(), tensor.data.size());
    out.Commit();
  } catch (const std::runtime_error& e) {
    throw SafetensorsError(e.what());
  }
}

}  // namespace cgmatch
