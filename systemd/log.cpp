#include "systemd/log.h"

#include <sys/stat.h>

#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace rttloc::sd {
namespace {

struct LogState {
  std::string ident = "rttloc";
  LogLevel max_level = LogLevel::kInfo;
  int journal = -1;  // -1: not checked yet
};

LogState& State() {
  static LogState state;
  return state;
}

// systemd sets JOURNAL_STREAM=<device>:<inode> for the stream it connected stderr to.
bool StderrIsJournal() {
  const char* stream = std::getenv("JOURNAL_STREAM");
  if (stream == nullptr) return false;
  struct stat st {};
  if (fstat(2, &st) != 0) return false;
  unsigned long long device = 0, inode = 0;
  if (std::sscanf(stream, "%llu:%llu", &device, &inode) != 2) return false;
  return device == static_cast<unsigned long long>(st.st_dev) &&
         inode == static_cast<unsigned long long>(st.st_ino);
}

const char* LevelWord(LogLevel level) {
  switch (level) {
    case LogLevel::kError:
      return "error: ";
    case LogLevel::kWarning:
      return "warning: ";
    default:
      return "";
  }
}

}  // namespace

void SetLogIdent(std::string ident) { State().ident = std::move(ident); }
void SetMaxLogLevel(LogLevel level) { State().max_level = level; }
LogLevel MaxLogLevel() { return State().max_level; }

bool ParseLogLevel(const std::string& name, LogLevel* level) {
  static constexpr std::pair<std::string_view, LogLevel> kNames[] = {
      {"err", LogLevel::kError},     {"error", LogLevel::kError}, {"warning", LogLevel::kWarning},
      {"notice", LogLevel::kNotice}, {"info", LogLevel::kInfo},   {"debug", LogLevel::kDebug}};
  for (const auto& [text, value] : kNames) {
    if (name == text) {
      *level = value;
      return true;
    }
  }
  return false;
}

void Log(LogLevel level, const char* format, ...) {
  LogState& state = State();
  if (static_cast<int>(level) > static_cast<int>(state.max_level)) return;
  if (state.journal < 0) state.journal = StderrIsJournal() ? 1 : 0;
  char message[2048];
  va_list args;
  va_start(args, format);
  std::vsnprintf(message, sizeof(message), format, args);
  va_end(args);
  // One write per line, so concurrent writers do not interleave within a line.
  if (state.journal == 1) {
    std::fprintf(stderr, "<%d>%s\n", static_cast<int>(level), message);
  } else {
    std::fprintf(stderr, "%s: %s%s\n", state.ident.c_str(), LevelWord(level), message);
  }
  std::fflush(stderr);
}

}  // namespace rttloc::sd
