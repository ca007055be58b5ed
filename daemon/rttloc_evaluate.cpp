// rttloc evaluate (stub until implemented).
#include <cstdio>

#include "daemon/rttloc_commands.h"

namespace rttloc::daemon {

void RegisterEvaluate(CLI::App& app) {
  CLI::App* command = app.add_subcommand("evaluate", "not implemented yet");
  command->callback([]() {
    std::fprintf(stderr, "rttloc evaluate: not implemented yet\n");
    CommandStatus() = 2;
  });
}

}  // namespace rttloc::daemon
