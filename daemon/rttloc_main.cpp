// rttloc: the offline tool. Makes scenarios and replays, imports public data sets, runs the
// pipeline on replays and reports accuracy, estimates models and offsets, draws maps.
#include <cstdio>

#include "daemon/rttloc_commands.h"

namespace rttloc::daemon {

int& CommandStatus() {
  static int status = 0;
  return status;
}

}  // namespace rttloc::daemon

int main(int argc, char** argv) {
  CLI::App app{"rttloc: offline tools for the rttloc indoor positioning engine"};
  app.require_subcommand(1);
  rttloc::daemon::RegisterSimulate(app);
  rttloc::daemon::RegisterImport(app);
  rttloc::daemon::RegisterEvaluate(app);
  rttloc::daemon::RegisterRender(app);
  rttloc::daemon::RegisterCalibrate(app);
  CLI11_PARSE(app, argc, argv);
  return rttloc::daemon::CommandStatus();
}
