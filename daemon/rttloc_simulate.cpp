// rttloc simulate (stub until implemented).
#include <cstdio>

#include "daemon/rttloc_commands.h"

namespace rttloc::daemon {

void RegisterSimulate(CLI::App& app) {
  CLI::App* command = app.add_subcommand("simulate", "not implemented yet");
  command->callback([]() {
    std::fprintf(stderr, "rttloc simulate: not implemented yet\n");
    CommandStatus() = 2;
  });
}

}  // namespace rttloc::daemon
