#include "localization/localization_log.h"

#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace cgmatch {
namespace {

constexpr const char* kHeader =
    "name,status,fallback_image,num_retrieved,num_failed_pairs,num_matches,num_correspondences,num_inliers,seconds,"
    "qw,qx,qy,qz,tx,ty,tz,failure";
constexpr int kNumFields = 17;

}  // namespace

LocalizationLog::LocalizationLog(const std::string& path, bool append) : path_(path) {
  bool ends_mid_row = false;
  if (append) {
    std::ifstream existing(path, std::ios::binary | std::ios::ate);
    if (existing && existing.tellg() > 0) {
      existing.seekg(-1, std::ios::end);
      ends_mid_row = existing.get() != '\n';
    }
  }
  file_.open(path, append ? std::ios::app : std::ios::trunc);
  if (!file_) throw std::runtime_error(path + ": cannot write localization log");
  file_ << std::setprecision(17);
  if (!append || file_.tellp() == 0) file_ << kHeader << '\n' << std::flush;
  if (ends_mid_row) file_ << '\n' << std::flush;  // End the row a kill cut short; Read() drops it.
}

void LocalizationLog::Append(const QueryResult& r) {
  const char* status = !r.has_pose ? "no_pose" : r.used_fallback ? "fallback" : "localized";
  file_ << r.name << ',' << status << ',' << r.fallback_image << ',' << r.num_retrieved << ',' << r.num_failed_pairs
        << ',' << r.num_matches << ',' << r.num_correspondences << ',' << r.num_inliers << ',' << r.seconds;
  for (double q : r.pose.qvec) file_ << ',' << q;
  for (double t : r.pose.tvec) file_ << ',' << t;
  // The failure text may hold commas; it is the last field and quoted.
  file_ << ",\"" << r.failure << "\"\n" << std::flush;
  if (!file_) throw std::runtime_error(path_ + ": write error");
}

std::vector<QueryResult> LocalizationLog::Read(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw std::runtime_error(path + ": cannot open localization log");
  std::string line;
  if (!std::getline(file, line) || line != kHeader) {
    throw std::runtime_error(path + ": not a cgmatch localization log (unexpected header)");
  }
  std::vector<QueryResult> results;
  while (std::getline(file, line)) {
    if (file.eof()) break;  // No newline: the row was cut short.
    std::vector<std::string> fields;
    std::istringstream in(line);
    std::string field;
    for (int k = 0; k + 1 < kNumFields && std::getline(in, field, ','); ++k) fields.push_back(field);
    std::getline(in, field);
    fields.push_back(field);
    if (fields.size() != kNumFields || field.size() < 2 || field.front() != '"' || field.back() != '"') continue;
    try {
      QueryResult r;
      r.name = fields[0];
      r.has_pose = fields[1] != "no_pose";
      r.used_fallback = fields[1] == "fallback";
      r.fallback_image = fields[2];
      r.num_retrieved = std::stoul(fields[3]);
      r.num_failed_pairs = std::stoul(fields[4]);
      r.num_matches = std::stoul(fields[5]);
      r.num_correspondences = std::stoul(fields[6]);
      r.num_inliers = std::stoul(fields[7]);
      r.seconds = std::stod(fields[8]);
      for (int k = 0; k < 4; ++k) r.pose.qvec[k] = std::stod(fields[9 + k]);
      for (int k = 0; k < 3; ++k) r.pose.tvec[k] = std::stod(fields[13 + k]);
      r.failure = field.substr(1, field.size() - 2);
      results.push_back(std::move(r));
    } catch (const std::exception&) {
      continue;  // A damaged row: that query runs again.
    }
  }
  return results;
}

}  // namespace cgmatch
