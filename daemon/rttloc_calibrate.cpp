// rttloc calibrate (stub until implemented).
#include <cstdio>

#include "daemon/rttloc_commands.h"

namespace rttloc::daemon {

void RegisterCalibrate(CLI::App& app) {
  CLI::App* command = app.add_subcommand("calibrate", "not implemented yet");
  command->callback([]() {
    std::fprintf(stderr, "rttloc calibrate: not implemented yet\n");
    CommandStatus() = 2;
  });
}

}  // namespace rttloc::daemon
