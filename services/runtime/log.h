// A small leveled logger: one line per message on stderr, with a UTC timestamp, the service name
// and the level, so the interleaved output of several processes stays readable.
//
//   SetLogServiceName("tracker");
//   SetLogLevel(LogLevel::kDebug);
//   MOCAP_LOG(kInfo) << "loaded " << n << " skeletons from " << path;
//   // 2024-05-02T10:11:12.345Z tracker I loaded 2 skeletons from actors/
//
// A line is formatted in full and written with one call, so lines from different threads do not
// interleave. Messages below the current level cost one comparison.
#pragma once

#include <sstream>
#include <string>
#include <string_view>

#include "services/base/status.h"

namespace mocap::runtime {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kOff = 4 };

// "debug", "info", "warning" (or "warn"), "error", "off"; an error names the accepted words.
Result<LogLevel> ParseLogLevel(std::string_view text);

void SetLogServiceName(std::string name);
void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();

// Writes one line (the message without a trailing newline).
void Log(LogLevel level, std::string_view message);

// Collects one message and writes it when destroyed; use through MOCAP_LOG.
class LogLine {
 public:
  explicit LogLine(LogLevel level) : level_(level) {}
  ~LogLine() { Log(level_, stream_.str()); }
  LogLine(const LogLine&) = delete;
  LogLine& operator=(const LogLine&) = delete;
  template <typename T>
  LogLine& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }

 private:
  LogLevel level_;
  std::ostringstream stream_;
};

}  // namespace mocap::runtime

namespace mocap::runtime {
// Turns the streamed LogLine into void so that MOCAP_LOG is one expression (safe in an if
// without braces).
struct LogVoidify {
  void operator&(const LogLine&) {}
};
}  // namespace mocap::runtime

// MOCAP_LOG(kInfo) << ...; the message is not even formatted below the current level.
#define MOCAP_LOG(level)                                                        \
  (::mocap::runtime::LogLevel::level < ::mocap::runtime::GetLogLevel())        \
      ? (void)0                                                                 \
      : ::mocap::runtime::LogVoidify() & ::mocap::runtime::LogLine(::mocap::runtime::LogLevel::level)
