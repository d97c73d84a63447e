// How every output file is written. A regular file (or a new one) is written under a
// temporary name beside the final one and renamed over it only when every write, the fsync
// and the close succeeded: a reader (or a resumed run) never sees a half file under the final
// name, and a full disk, a write error or a kill leaves the previous file, or none, in place.
// A symlink is followed: its final target is replaced that way, and the link stays a link.
// A target that exists and is not a regular file (a character or block device, a FIFO, a
// socket, /dev/stdout) is written in place, streaming: it is never replaced by a file.
// "-" is standard output. Every write error is an exception naming the path.
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>

namespace cgmatch {

// Where the bytes for an output path go.
struct OutputTarget {
  enum class Kind {
    kReplace,  // A regular file (existing or new): temporary + fsync + rename over `path`.
    kInPlace,  // An existing non-regular file (device, FIFO, socket): opened and written.
    kStdout,   // "-": the process's standard output.
  };
  Kind kind = Kind::kReplace;
  std::string path;  // kReplace: the file to replace (a symlink's final target); else as given.
};

// Decides how `path` is written; throws std::runtime_error naming it for a directory, a
// symlink loop or a path whose folder cannot be read.
OutputTarget ResolveOutputTarget(const std::string& path);

// "<path>.tmp-<pid>": in the same folder, so that the rename is atomic.
std::string TemporaryPathFor(const std::string& path);

// Removes the temporaries of `path` that processes no longer running (gone, or zombies not
// yet reaped) left behind: a writer killed with SIGKILL cannot clean up after itself.
// Writers call it before they start.
void RemoveStaleTemporaries(const std::string& path);

// Moves a finished temporary file over `path`; throws std::runtime_error naming it.
void RenameOver(const std::string& temporary, const std::string& path);

// One output file, written as ResolveOutputTarget decides.
class AtomicFile {
 public:
  explicit AtomicFile(std::string path);  // Throws std::runtime_error naming `path`.
  ~AtomicFile();                          // Removes the temporary unless committed.
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::FILE* stream() { return file_; }
  void Write(const std::string& text) { Write(text.data(), text.size()); }
  void Write(const void* data, size_t size);
  // Checks every write, flushes, closes and (for a regular file) fsyncs and renames; throws
  // naming the path given.
  void Commit();
  const OutputTarget& target() const { return target_; }

 private:
  std::string path_;  // As given (the name errors use).
  OutputTarget target_;
  std::string temporary_;  // kReplace only.
  std::FILE* file_ = nullptr;
  bool committed_ = false;
};

// Writes `bytes` to `path` through an AtomicFile (e.g. an encoded image, a finished file).
void WriteOutputFile(const std::string& path, const std::string& bytes);

}  // namespace cgmatch
