// rttlocd.conf (DESIGN.md sec. 7): strict INI through inih. Every key has a unit in its name, a
// default, and a line in etc/rttlocd.conf; an unknown section or key, a key set twice, or a bad
// value is an error naming file, line and key.
#ifndef RTTLOC_DAEMON_CONFIG_H_
#define RTTLOC_DAEMON_CONFIG_H_

#include <filesystem>
#include <string>
#include <string_view>

#include "core/locator.h"
#include "core/pipeline.h"
#include "core/result.h"

namespace rttloc::daemon {

struct Config {
  core::PipelineOptions pipeline;
  core::LocatorOptions locator;
};

// Parses INI text; keys not given keep their defaults. The result is validated.
core::Result<Config> ParseConfig(std::string_view text, const std::string& source);
core::Result<Config> LoadConfig(const std::filesystem::path& path);

// Every key with its value, one "[Section] Key=value" line each, in a fixed order: for
// `--print-config`, and for tests comparing configurations.
std::string FormatConfig(const Config& config);

}  // namespace rttloc::daemon

#endif  // RTTLOC_DAEMON_CONFIG_H_
