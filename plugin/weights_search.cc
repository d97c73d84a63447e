#include "plugin/weights_search.h"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>

namespace cgmatch {
namespace {

namespace fs = std::filesystem;

// The file this code was loaded from: the executable, or the shared object (the Python
// module) that links it.
fs::path ThisBinary() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&ThisBinary), &info) && info.dli_fname) {
    std::error_code error;
    const fs::path path = fs::canonical(info.dli_fname, error);
    if (!error) return path;
  }
  return {};
}

}  // namespace

std::vector<std::string> WeightsSearchPath() {
  std::vector<std::string> folders;
  if (const char* env = std::getenv("CGMATCH_WEIGHTS_DIR"); env && *env) folders.push_back(env);
  const fs::path binary = ThisBinary();
  if (!binary.empty()) {
    // <prefix>/bin/cgmatch, build/plugin/cgmatch, build/python/cgmatch*.so: one level up;
    // <prefix>/lib/python3/dist-packages/cgmatch*.so: three levels up.
    fs::path prefix = binary.parent_path();
    for (int up = 0; up < 3; ++up) {
      prefix = prefix.parent_path();
      if (up != 1) folders.push_back((prefix / "share" / "cgmatch" / "weights").string());
    }
  }
  return folders;
}

std::string FindShippedWeights(const std::string& file_name) {
  for (const auto& folder : WeightsSearchPath()) {
    const fs::path path = fs::path(folder) / file_name;
    std::error_code error;
    if (fs::is_regular_file(path, error)) return path.string();
  }
  return "";
}

}  // namespace cgmatch
