// rttlocd's state on disk: the offsets learned while running (core/offset_state.h), kept across
// restarts. Written atomically (a crash leaves the old file or the new one); read back at start
// and on reload; a torn or corrupt file is set aside and learning starts again.
#ifndef RTTLOC_DAEMON_STATE_STORE_H_
#define RTTLOC_DAEMON_STATE_STORE_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "core/offset_state.h"
#include "core/result.h"
#include "daemon/config.h"

namespace rttloc::daemon {

// Replaces `path` by `text` so that readers, and a crash at any point, see the old file or the new
// one: writes "<path>.tmp" in the same folder, fsyncs it, renames it over `path`, fsyncs the
// folder. On failure `path` is untouched and the temporary file removed.
core::Result<void> WriteFileAtomically(const std::filesystem::path& path, std::string_view text);

// The first folder of a systemd directory variable's value ($STATE_DIRECTORY,
// $CONFIGURATION_DIRECTORY: a colon-separated list when the unit names several); empty when unset.
std::string FirstDirectory(const char* directories);

// Where the offsets live: [Calibration] StateFile= when set, else offsets.json in systemd's
// StateDirectory= (`state_directory`: the value of $STATE_DIRECTORY, a colon-separated list, the
// first taken), else nowhere (empty: nothing is persisted).
std::filesystem::path OffsetStatePath(const DaemonOptions& options, const char* state_directory);

struct LoadedOffsets {
  core::OffsetState state;  // every device's offsets (none when there is nothing usable)
  std::string warning;      // one sentence when the file was corrupt, unreadable or another site's
  std::string note;         // one sentence when there is no file yet, for the info log
  std::filesystem::path set_aside;  // where a corrupt file went
};

// Reads the state file for `site_name`. A missing file is no warning (a first run). A file that
// does not parse is renamed to "<path>.corrupt-<now_unix_s>" and ignored; one for another site, or
// one that cannot be read, is ignored. Never fails: the daemon carries on without.
LoadedOffsets LoadOffsetState(const std::filesystem::path& path, const std::string& site_name,
                              int64_t now_unix_s);

// Writes `state` (core/offset_state.h) atomically.
core::Result<void> SaveOffsetState(const std::filesystem::path& path,
                                   const core::OffsetState& state);

}  // namespace rttloc::daemon

#endif  // RTTLOC_DAEMON_STATE_STORE_H_
