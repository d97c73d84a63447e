#include "db_io/query_list.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include "db_io/atomic_file.h"
#include "db_io/text_fields.h"

namespace cgmatch {
namespace {

std::string ReadWholeFile(const std::string& path, const char* what) {
  if (std::filesystem::is_directory(path)) throw QueryListParseError(path + ": is a folder, not a " + what);
  std::ifstream file(path, std::ios::binary);
  if (!file) throw QueryListParseError(path + ": cannot open " + what);
  std::ostringstream text;
  text << file.rdbuf();
  if (file.bad()) throw QueryListParseError(path + ": read error");
  return text.str();
}

// Calls `parse_line` with the fields of every non-empty line and a function that throws
// an error naming the source and line.
template <typename ParseLine>
void ForEachLine(const std::string& text, const std::string& source_name, const char* what,
                 ParseLine parse_line) {
  std::istringstream in(text);
  std::string line;
  int line_number = 0;
  auto fail = [&](const std::string& why) {
    throw QueryListParseError(source_name + ":" + std::to_string(line_number) + ": " + why);
  };
  std::vector<std::string> fields;
  while (std::getline(in, line)) {
    ++line_number;
    if (!SplitFields(line, &fields)) fail(std::string("binary data, not ") + what);
    if (!fields.empty()) parse_line(fields, fail);
  }
}

template <typename Fail>
double ParseNumber(const std::string& token, const char* what, const Fail& fail) {
  size_t used = 0;
  double value = 0;
  try {
    value = std::stod(token, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != token.size() || !std::isfinite(value)) fail(std::string(what) + " '" + token + "' is not a finite number");
  return value;
}

template <typename Fail>
uint64_t ParseSize(const std::string& token, const char* what, const Fail& fail) {
  const double value = ParseNumber(token, what, fail);
  if (value < 1 || value != std::floor(value) || value > 1e6) {
    fail(std::string(what) + " '" + token + "' is not a positive integer");
  }
  return static_cast<uint64_t>(value);
}

}  // namespace

std::vector<QueryWithIntrinsics> ParseQueryList(const std::string& text, const std::string& source_name) {
  std::vector<QueryWithIntrinsics> queries;
  std::set<std::string> names;
  ForEachLine(text, source_name, "a query list", [&](const std::vector<std::string>& f, const auto& fail) {
    if (f.size() < 4) fail("expected 'name MODEL WIDTH HEIGHT params...', found " + std::to_string(f.size()) + " fields");
    const CameraModelInfo* model = nullptr;
    try {
      model = &CameraModelByName(f[1]);
    } catch (const std::exception& e) {
      fail(e.what());
    }
    if (f.size() != 4 + static_cast<size_t>(model->num_params)) {
      fail(std::string("camera model ") + model->name + " takes " + std::to_string(model->num_params) +
           " parameters, found " + std::to_string(f.size() - 4));
    }
    std::vector<double> params;
    for (size_t k = 4; k < f.size(); ++k) params.push_back(ParseNumber(f[k], "parameter", fail));
    if (!names.insert(f[0]).second) fail("query '" + f[0] + "' listed twice");
    QueryWithIntrinsics q;
    q.name = f[0];
    const uint64_t width = ParseSize(f[2], "width", fail), height = ParseSize(f[3], "height", fail);
    try {
      q.camera = CameraFromParams(model->name, width, height, params);
    } catch (const std::invalid_argument& e) {
      fail("query '" + f[0] + "': " + e.what());
    }
    q.camera.has_prior_focal_length = true;
    queries.push_back(std::move(q));
  });
  return queries;
}

std::vector<QueryWithIntrinsics> ReadQueryList(const std::string& path) {
  return ParseQueryList(ReadWholeFile(path, "query list"), path);
}

std::vector<std::string> ReadNameList(const std::string& path) {
  std::vector<std::string> names;
  std::set<std::string> seen;
  ForEachLine(ReadWholeFile(path, "name list"), path, "a name list",
              [&](const std::vector<std::string>& f, const auto& fail) {
                if (!seen.insert(f[0]).second) fail("'" + f[0] + "' listed twice");
                names.push_back(f[0]);
              });
  return names;
}

void WriteQueryList(const std::string& path, const std::vector<QueryWithIntrinsics>& queries) {
  std::ostringstream text;
  text << std::setprecision(17);
  for (const auto& q : queries) {
    CheckNameForTextFormats(q.name, path);
    text << q.name << ' ' << CameraModelById(q.camera.model_id).name << ' ' << q.camera.width << ' '
         << q.camera.height;
    for (double p : q.camera.params) text << ' ' << p;
    text << '\n';
  }
  AtomicFile file(path);
  file.Write(text.str());
  file.Commit();
}

std::map<std::string, CameraPose> ParsePoses(const std::string& text, const std::string& source_name) {
  std::map<std::string, CameraPose> poses;
  ForEachLine(text, source_name, "a pose file", [&](const std::vector<std::string>& f, const auto& fail) {
    if (f.size() != 8) fail("expected 'name qw qx qy qz tx ty tz', found " + std::to_string(f.size()) + " fields");
    CameraPose pose;
    for (int k = 0; k < 4; ++k) pose.qvec[k] = ParseNumber(f[1 + k], "quaternion component", fail);
    for (int k = 0; k < 3; ++k) pose.tvec[k] = ParseNumber(f[5 + k], "translation component", fail);
    const double norm = std::sqrt(pose.qvec[0] * pose.qvec[0] + pose.qvec[1] * pose.qvec[1] +
                                  pose.qvec[2] * pose.qvec[2] + pose.qvec[3] * pose.qvec[3]);
    if (norm < 1e-12) fail("zero quaternion for '" + f[0] + "'");
    for (double& q : pose.qvec) q /= norm;
    if (!poses.emplace(f[0], pose).second) fail("pose of '" + f[0] + "' given twice");
  });
  return poses;
}

std::map<std::string, CameraPose> ReadPoses(const std::string& path) {
  return ParsePoses(ReadWholeFile(path, "pose file"), path);
}

void WritePoses(const std::string& path, const std::vector<std::pair<std::string, CameraPose>>& poses) {
  std::ostringstream text;
  text << std::setprecision(17);
  for (const auto& [name, pose] : poses) {
    CheckNameForTextFormats(name, path);
    text << name;
    for (double q : pose.qvec) text << ' ' << q;
    for (double t : pose.tvec) text << ' ' << t;
    text << '\n';
  }
  AtomicFile file(path);
  file.Write(text.str());
  file.Commit();
}

}  // namespace cgmatch
