#include "localization/colmap_logging.h"

#include <glog/logging.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>

namespace cgmatch {
namespace {

class OneLineSink : public google::LogSink {
 public:
  void send(google::LogSeverity severity, const char* /*full_filename*/, const char* base_filename, int line,
            const google::LogMessageTime& /*time*/, const char* message, size_t message_len) override {
    if (severity < google::GLOG_WARNING) return;
    // One line each: a message's own line breaks become "; ".
    std::string text(message, message_len);
    for (size_t at = text.find('\n'); at != std::string::npos; at = text.find('\n', at)) text.replace(at, 1, "; ");
    message = text.c_str();
    const int n = static_cast<int>(text.size());
    if (severity == google::GLOG_FATAL) {
      // Exit here rather than in the failure function: glog writes its "Check failure
      // stack trace" banner between the two. (_exit runs no destructors: committed database
      // state is kept as after a kill, and --resume continues from it.)
      std::fprintf(stderr, "cgmatch: error: the COLMAP library stopped on an input it cannot handle: %.*s (%s:%d)\n", n,
                   message, base_filename, line);
      std::fflush(stderr);
      _exit(1);
    }
    std::fprintf(stderr, "cgmatch: %s (COLMAP): %.*s\n", severity == google::GLOG_WARNING ? "warning" : "error", n,
                 message);
  }
};

// Reached only if a FATAL message bypasses the sinks.
[[noreturn]] void ExitOnFailure() {
  std::fprintf(stderr, "cgmatch: error: the COLMAP library stopped on an input it cannot handle\n");
  std::fflush(stderr);
  _exit(1);
}

}  // namespace

void InstallColmapLogging() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (!google::IsGoogleLoggingInitialized()) google::InitGoogleLogging("cgmatch");
    for (int severity = 0; severity < google::NUM_SEVERITIES; ++severity) google::SetLogDestination(severity, "");
    FLAGS_logtostderr = false;
    FLAGS_stderrthreshold = google::NUM_SEVERITIES;  // The sink prints instead, one line each.
    static OneLineSink sink;
    google::AddLogSink(&sink);
    google::InstallFailureFunction(&ExitOnFailure);
  });
}

}  // namespace cgmatch
