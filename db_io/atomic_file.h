// Files written under a temporary name beside the final one and renamed over it only when
// every write and the close succeeded. A reader (or a resumed run) never sees a half file
// under the final name: a full disk, a write error or a kill leaves the previous file, or
// none, in place.
#pragma once

#include <cstdio>
#include <string>

namespace cgmatch {

// "<path>.tmp-<pid>": in the same folder, so that the rename is atomic.
std::string TemporaryPathFor(const std::string& path);

// Removes the temporaries of `path` that processes no longer running (gone, or zombies not
// yet reaped) left behind: a writer killed with SIGKILL cannot clean up after itself.
// Writers call it before they start.
void RemoveStaleTemporaries(const std::string& path);

// Moves a finished temporary file over `path`; throws std::runtime_error naming it.
void RenameOver(const std::string& temporary, const std::string& path);

class AtomicFile {
 public:
  explicit AtomicFile(std::string path);  // Throws std::runtime_error naming `path`.
  ~AtomicFile();                          // Removes the temporary unless committed.
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::FILE* stream() { return file_; }
  void Write(const std::string& text);
  // Checks every write, flushes, closes and renames; throws naming the final path.
  void Commit();

 private:
  std::string path_, temporary_;
  std::FILE* file_ = nullptr;
  bool committed_ = false;
};

}  // namespace cgmatch
