// rttloc import (stub until implemented).
#include <cstdio>

#include "daemon/rttloc_commands.h"

namespace rttloc::daemon {

void RegisterImport(CLI::App& app) {
  CLI::App* command = app.add_subcommand("import", "not implemented yet");
  command->callback([]() {
    std::fprintf(stderr, "rttloc import: not implemented yet\n");
    CommandStatus() = 2;
  });
}

}  // namespace rttloc::daemon
