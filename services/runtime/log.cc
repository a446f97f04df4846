#include "services/runtime/log.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <ctime>
#include <mutex>

#include "services/runtime/clock.h"

namespace mocap::runtime {

namespace {
std::atomic<LogLevel> g_level{LogLevel::kInfo};
std::mutex g_mutex;
std::string& ServiceName() {
  static std::string* name = new std::string("mocap");
  return *name;
}
char LevelLetter(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug: return 'D';
    case LogLevel::kInfo: return 'I';
    case LogLevel::kWarning: return 'W';
    case LogLevel::kError: return 'E';
    case LogLevel::kOff: return '-';
  }
  return '?';
}
}  // namespace

Result<LogLevel> ParseLogLevel(std::string_view text) {
  if (text == "debug") return LogLevel::kDebug;
  if (text == "info") return LogLevel::kInfo;
  if (text == "warning" || text == "warn") return LogLevel::kWarning;
  if (text == "error") return LogLevel::kError;
  if (text == "off") return LogLevel::kOff;
  return InvalidArgument("log level '" + std::string(text) +
                         "' is not one of debug, info, warning, error, off");
}

void SetLogServiceName(std::string name) {
  std::lock_guard lock(g_mutex);
  ServiceName() = std::move(name);
}
void SetLogLevel(LogLevel level) { g_level = level; }
LogLevel GetLogLevel() { return g_level; }

void Log(LogLevel level, std::string_view message) {
  if (level < g_level.load() || level == LogLevel::kOff) return;
  const int64_t now = WallTimeNs();
  const time_t seconds = static_cast<time_t>(now / 1'000'000'000);
  tm utc{};
  gmtime_r(&seconds, &utc);
  char stamp[64];
  std::snprintf(stamp, sizeof stamp, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", utc.tm_year + 1900,
                utc.tm_mon + 1, utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec,
                static_cast<int>((now / 1'000'000) % 1000));
  std::lock_guard lock(g_mutex);
  std::string line;
  line.reserve(message.size() + 64);
  line.append(stamp).append(" ").append(ServiceName()).append(" ");
  line.push_back(LevelLetter(level));
  line.append(" ").append(message).append("\n");
  // One write per line keeps lines of concurrent processes on a shared terminal whole.
  ssize_t ignored = ::write(2, line.data(), line.size());
  (void)ignored;
}

}  // namespace mocap::runtime
