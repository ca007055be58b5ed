// rttloc render (stub until implemented).
#include <cstdio>

#include "daemon/rttloc_commands.h"

namespace rttloc::daemon {

void RegisterRender(CLI::App& app) {
  CLI::App* command = app.add_subcommand("render", "not implemented yet");
  command->callback([]() {
    std::fprintf(stderr, "rttloc render: not implemented yet\n");
    CommandStatus() = 2;
  });
}

}  // namespace rttloc::daemon
