#include "db_io/atomic_file.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace cgmatch {

std::string TemporaryPathFor(const std::string& path) { return path + ".tmp-" + std::to_string(getpid()); }

namespace {

// A process that no longer runs: gone, or a zombie (killed, not yet reaped by its parent).
bool ProcessIsGone(long pid) {
  if (kill(static_cast<pid_t>(pid), 0) != 0) return errno == ESRCH;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return false;
  const auto close = line.rfind(')');  // "pid (comm) state ...": comm may hold spaces.
  return close != std::string::npos && close + 2 < line.size() && line[close + 2] == 'Z';
}

}  // namespace

void RemoveStaleTemporaries(const std::string& path) {
  const std::filesystem::path final_path(path);
  const std::filesystem::path folder = final_path.has_parent_path() ? final_path.parent_path() : ".";
  const std::string prefix = final_path.filename().string() + ".tmp-";
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(folder, error)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    std::string digits = name.substr(prefix.size());
    // A temporary SQLite database leaves its rollback journal beside it when killed.
    const std::string journal = "-journal";
    if (digits.size() > journal.size() && digits.compare(digits.size() - journal.size(), journal.size(), journal) == 0) {
      digits.resize(digits.size() - journal.size());
    }
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::strtol(digits.c_str(), nullptr, 10);
    if (pid != getpid() && ProcessIsGone(pid)) {
      std::filesystem::remove(entry.path(), error);
    }
  }
}

void RenameOver(const std::string& temporary, const std::string& path) {
  std::error_code error;
  std::filesystem::rename(temporary, path, error);
  if (error) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw std::runtime_error(path + ": cannot move the finished file into place (" + error.message() + ")");
  }
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)), temporary_(TemporaryPathFor(path_)) {
  RemoveStaleTemporaries(path_);
  file_ = std::fopen(temporary_.c_str(), "wb");
  if (!file_) throw std::runtime_error(path_ + ": cannot write (" + std::strerror(errno) + ")");
}

AtomicFile::~AtomicFile() {
  if (committed_) return;
  if (file_) std::fclose(file_);
  std::error_code ignored;
  std::filesystem::remove(temporary_, ignored);
}

void AtomicFile::Write(const std::string& text) {
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size()) {
    throw std::runtime_error(path_ + ": write error (" + std::strerror(errno) + "); the file was not written");
  }
}

void AtomicFile::Commit() {
  const bool written = std::fflush(file_) == 0 && !std::ferror(file_) && fsync(fileno(file_)) == 0;
  const int write_errno = errno;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!written || !closed) {
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
    throw std::runtime_error(path_ + ": write error (" + std::strerror(written ? errno : write_errno) +
                             "); the file was not written");
  }
  RenameOver(temporary_, path_);
  committed_ = true;
}

}  // namespace cgmatch
