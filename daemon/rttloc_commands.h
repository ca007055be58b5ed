// The subcommands of `rttloc`, the offline tool (DESIGN.md sec. 5). Each Register* adds its
// subcommand to the app; the callback runs it and returns the process exit code through
// CommandStatus.
#ifndef RTTLOC_DAEMON_RTTLOC_COMMANDS_H_
#define RTTLOC_DAEMON_RTTLOC_COMMANDS_H_

#include <CLI/CLI.hpp>

namespace rttloc::daemon {

// Where subcommand callbacks leave their exit code (0 = success).
int& CommandStatus();

void RegisterSimulate(CLI::App& app);
void RegisterImport(CLI::App& app);
void RegisterEvaluate(CLI::App& app);
void RegisterRender(CLI::App& app);
void RegisterCalibrate(CLI::App& app);

}  // namespace rttloc::daemon

#endif  // RTTLOC_DAEMON_RTTLOC_COMMANDS_H_
