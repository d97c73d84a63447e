#include "db_io/atomic_file.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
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

namespace {

std::string ErrnoText(int error) { return std::strerror(error); }

// Paths the kernel resolves to an open file of this process (a pipe, a terminal, a socket):
// never replaced, whatever they point to.
bool IsDescriptorAlias(const std::string& path) {
  for (const char* prefix : {"/dev/stdout", "/dev/stderr", "/dev/fd/", "/proc/"}) {
    if (path.rfind(prefix, 0) == 0) return true;
  }
  return false;
}

}  // namespace

OutputTarget ResolveOutputTarget(const std::string& path) {
  if (path == "-") return {OutputTarget::Kind::kStdout, path};
  if (path.empty()) throw std::runtime_error("an output path is empty");
  struct stat followed {};
  if (::stat(path.c_str(), &followed) == 0) {
    if (S_ISDIR(followed.st_mode)) throw std::runtime_error(path + ": is a folder, not a file");
    if (!S_ISREG(followed.st_mode) || IsDescriptorAlias(path)) return {OutputTarget::Kind::kInPlace, path};
  }
  // A regular file, a new one, or a symlink (possibly dangling) to either: the final target
  // is what gets replaced, so the link stays a link.
  std::filesystem::path current(path);
  for (int hops = 0;; ++hops) {
    struct stat own {};
    if (::lstat(current.c_str(), &own) != 0) {
      if (errno == ENOENT) return {OutputTarget::Kind::kReplace, current.string()};
      throw std::runtime_error(path + ": cannot write (" + ErrnoText(errno) + ")");
    }
    if (!S_ISLNK(own.st_mode)) return {OutputTarget::Kind::kReplace, current.string()};
    if (hops == 40) throw std::runtime_error(path + ": cannot write (too many levels of symbolic links)");
    std::error_code error;
    const std::filesystem::path link = std::filesystem::read_symlink(current, error);
    if (error) throw std::runtime_error(path + ": cannot read the symbolic link (" + error.message() + ")");
    current = link.is_absolute() ? link : current.parent_path() / link;
  }
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)), target_(ResolveOutputTarget(path_)) {
  switch (target_.kind) {
    case OutputTarget::Kind::kReplace:
      temporary_ = TemporaryPathFor(target_.path);
      RemoveStaleTemporaries(target_.path);
      file_ = std::fopen(temporary_.c_str(), "wb");
      break;
    case OutputTarget::Kind::kInPlace: {
      // O_NOCTTY: a terminal given as the output never becomes the controlling one.
      const int fd = ::open(path_.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY);
      file_ = fd >= 0 ? ::fdopen(fd, "wb") : nullptr;
      if (fd >= 0 && !file_) ::close(fd);
      break;
    }
    case OutputTarget::Kind::kStdout: {
      std::fflush(stdout);  // What the process printed before comes first.
      const int fd = ::dup(STDOUT_FILENO);
      file_ = fd >= 0 ? ::fdopen(fd, "wb") : nullptr;
      if (fd >= 0 && !file_) ::close(fd);
      break;
    }
  }
  if (!file_) throw std::runtime_error(path_ + ": cannot write (" + ErrnoText(errno) + ")");
}

AtomicFile::~AtomicFile() {
  if (committed_) return;
  if (file_) std::fclose(file_);
  if (target_.kind == OutputTarget::Kind::kReplace) {
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
  }
}

void AtomicFile::Write(const void* data, size_t size) {
  if (std::fwrite(data, 1, size, file_) != size) {
    throw std::runtime_error(path_ + ": write error (" + ErrnoText(errno) + "); the file was not written");
  }
}

void AtomicFile::Commit() {
  const bool replace = target_.kind == OutputTarget::Kind::kReplace;
  errno = 0;
  // fsync only where there is a file to make durable (a pipe or a device refuses it).
  const bool written = std::fflush(file_) == 0 && !std::ferror(file_) && (!replace || fsync(fileno(file_)) == 0);
  const int write_errno = errno;
  const bool closed = std::fclose(file_) == 0;
  const int close_errno = errno;
  file_ = nullptr;
  if (!written || !closed) {
    if (replace) {
      std::error_code ignored;
      std::filesystem::remove(temporary_, ignored);
    }
    const int error = !written ? write_errno : close_errno;
    throw std::runtime_error(path_ + ": write error (" + (error ? ErrnoText(error) : std::string("short write")) +
                             (replace ? "); the file was not written" : ")"));
  }
  if (replace) RenameOver(temporary_, target_.path);
  committed_ = true;
}

void WriteOutputFile(const std::string& path, const std::string& bytes) {
  AtomicFile file(path);
  file.Write(bytes);
  file.Commit();
}

}  // namespace cgmatch
