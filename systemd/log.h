// Logging to stderr, as systemd's daemons do: with sd-daemon level prefixes ("<3>...") when stderr
// is the journal ($JOURNAL_STREAM names it), else "ident: level: message" lines for a terminal.
#ifndef RTTLOC_SYSTEMD_LOG_H_
#define RTTLOC_SYSTEMD_LOG_H_

#include <string>

namespace rttloc::sd {

enum class LogLevel { kError = 3, kWarning = 4, kNotice = 5, kInfo = 6, kDebug = 7 };

// The program name for terminal output, and the most verbose level written (default kInfo).
void SetLogIdent(std::string ident);
void SetMaxLogLevel(LogLevel level);
LogLevel MaxLogLevel();
// Parses "err", "warning", "notice", "info", "debug"; false if unknown.
bool ParseLogLevel(const std::string& name, LogLevel* level);

void Log(LogLevel level, const char* format, ...) __attribute__((format(printf, 2, 3)));

}  // namespace rttloc::sd

#endif  // RTTLOC_SYSTEMD_LOG_H_
