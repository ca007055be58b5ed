// daemon_bench: rttlocd end to end on the simulated box store at 4 Hz (a benchmark program, not a
// test). Starts a private dbus-daemon and rttlocd --backend sim, listens to the Updated signal
// like any client, and reports
//   - latency from a range result to the Updated signal on the bus: the signal's arrival
//     (CLOCK_REALTIME) minus its TimestampUSec, which is the measurement's completion time, so it
//     covers the timer wakeup, the grid update, the estimate and the bus;
//   - rttlocd's resident memory (VmRSS, and VmHWM, the peak) after the warm-up and at the end;
//   - rttlocd's CPU time (user + system, /proc/<pid>/stat) over the steady window, as a share of
//     one core.
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <systemd/sd-bus.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "systemd/bus.h"
#include "systemd/event_loop.h"

namespace {

using rttloc::sd::ClockUsec;

pid_t Spawn(const std::vector<std::string>& argv, const std::string& log) {
  const pid_t pid = fork();
  if (pid != 0) return pid;
  prctl(PR_SET_PDEATHSIG, SIGKILL);
  const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0) {
    dup2(fd, 1);
    dup2(fd, 2);
  }
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  execvp(args[0], args.data());
  _exit(127);
}

void Stop(pid_t pid) {
  if (pid <= 0) return;
  kill(pid, SIGTERM);
  for (int i = 0; i < 100; ++i) {
    if (waitpid(pid, nullptr, WNOHANG) == pid) return;
    usleep(50'000);
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
}

struct ProcSample {
  double cpu_s = 0;    // utime + stime
  double rss_mb = 0;   // VmRSS
  double peak_mb = 0;  // VmHWM
};

ProcSample Sample(pid_t pid) {
  ProcSample sample;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const size_t close = text.rfind(')');
  if (close != std::string::npos) {
    std::istringstream fields(text.substr(close + 2));
    std::vector<std::string> f;
    for (std::string field; fields >> field;) f.push_back(field);
    // After the command: state is field 3; utime and stime are fields 14 and 15.
    if (f.size() > 12) {
      sample.cpu_s =
          (std::stod(f[11]) + std::stod(f[12])) / static_cast<double>(sysconf(_SC_CLK_TCK));
    }
  }
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0) sample.rss_mb = std::stod(line.substr(6)) / 1024.0;
    if (line.rfind("VmHWM:", 0) == 0) sample.peak_mb = std::stod(line.substr(6)) / 1024.0;
  }
  return sample;
}

// The 1-minute load average: other work on the machine delays the daemon's wakeups.
double LoadAverage() {
  std::ifstream in("/proc/loadavg");
  double load = NAN;
  in >> load;
  return load;
}

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return NAN;
  std::sort(values.begin(), values.end());
  const double rank = q * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(rank));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (values[hi] - values[lo]) * (rank - static_cast<double>(lo));
}

struct Listener {
  bool steady = false;
  std::vector<double> latency_ms;
  size_t fixes = 0;

  static int OnUpdated(sd_bus_message* m, void* userdata, sd_bus_error*) {
    const uint64_t arrived_usec = ClockUsec(CLOCK_REALTIME);
    auto* self = static_cast<Listener*>(userdata);
    uint64_t timestamp_usec = 0;
    if (sd_bus_message_enter_container(m, 'a', "{sv}") < 0) return 0;
    while (sd_bus_message_enter_container(m, 'e', "sv") > 0) {
      const char* key = nullptr;
      sd_bus_message_read_basic(m, 's', &key);
      if (std::string(key) == "TimestampUSec") {
        sd_bus_message_read(m, "v", "t", &timestamp_usec);
      } else {
        sd_bus_message_skip(m, "v");
      }
      sd_bus_message_exit_container(m);
    }
    ++self->fixes;
    if (self->steady && timestamp_usec > 0) {
      self->latency_ms.push_back(static_cast<double>(arrived_usec - timestamp_usec) / 1000.0);
    }
    return 0;
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"daemon_bench: rttlocd's latency, memory and CPU on the simulated box store"};
  std::string rttlocd = "rttlocd";
  double seconds = 120, warmup = 20;
  std::string scenario = "boxstore";
  std::string site;  // default: the scenario's own, offsets included
  bool legacy_aps = false;
  bool json = false;
  app.add_option("--rttlocd", rttlocd, "the rttlocd to measure");
  app.add_option("--seconds", seconds, "length of the measured (steady) window");
  app.add_option("--warmup", warmup, "seconds before it (start-up, first scans, convergence)");
  app.add_option("--scenario", scenario, "sim scenario");
  app.add_option("--site", site,
                 "site file for rttlocd (one without offsets measures self-calibration)");
  app.add_flag("--legacy-aps", legacy_aps, "simulated APs answer one-sided only");
  app.add_flag("--json", json, "one JSON object");
  CLI11_PARSE(app, argc, argv);

  char dir_template[] = "/tmp/rttloc-bench.XXXXXX";
  const std::string dir = mkdtemp(dir_template);
  const std::string address = "unix:path=" + dir + "/bus";
  const std::string conf = dir + "/rttlocd.conf";
  std::ofstream(conf) << "[Daemon]\nBackend=sim\nSimScenario=" << scenario
                      << "\nSimFtmResponders=" << (legacy_aps ? "no" : "yes") << "\n";
  const pid_t bus_pid =
      Spawn({"dbus-daemon", "--session", "--nofork", "--nopidfile", "--address=" + address},
            dir + "/dbus.log");
  struct stat st {};
  for (int i = 0; i < 200 && stat((dir + "/bus").c_str(), &st) != 0; ++i) usleep(25'000);
  std::vector<std::string> daemon_args = {rttlocd, "--config", conf, "--bus", address};
  if (!site.empty()) daemon_args.insert(daemon_args.end(), {"--site", site});
  const pid_t daemon_pid = Spawn(daemon_args, dir + "/rttlocd.log");
  int status = 1;
  auto finish = [&](int code) {
    Stop(daemon_pid);
    Stop(bus_pid);
    std::system(("rm -rf " + dir).c_str());
    return code;
  };

  auto bus = rttloc::sd::OpenBus(address);
  if (!bus) {
    std::fprintf(stderr, "daemon_bench: %s\n", bus.error().ToString().c_str());
    return finish(1);
  }
  auto loop = rttloc::sd::EventLoop::Create();
  Listener listener;
  sd_bus_slot* slot = nullptr;
  if (sd_bus_match_signal(bus->get(), &slot, rttloc::sd::kBusName, rttloc::sd::kPositionPath,
                          rttloc::sd::kPositionInterface, "Updated", Listener::OnUpdated,
                          &listener) < 0 ||
      sd_bus_attach_event(bus->get(), (*loop)->get(), 0) < 0) {
    std::fprintf(stderr, "daemon_bench: cannot listen on %s\n", address.c_str());
    return finish(1);
  }
  rttloc::sd::SdBusSlotPtr owned_slot(slot);

  ProcSample start_sample, end_sample;
  uint64_t start_usec = 0, end_usec = 0;
  double start_load = NAN, end_load = NAN;
  auto begin = (*loop)->AddTimer([&] {
    listener.steady = true;
    start_load = LoadAverage();
    start_sample = Sample(daemon_pid);
    start_usec = ClockUsec(CLOCK_MONOTONIC);
  });
  auto end = (*loop)->AddTimer([&] {
    end_sample = Sample(daemon_pid);
    end_load = LoadAverage();
    end_usec = ClockUsec(CLOCK_MONOTONIC);
    (*loop)->Exit(0);
  });
  const uint64_t now = (*loop)->NowUsec();
  (void)begin->ArmAt(now + static_cast<uint64_t>(warmup * 1e6));
  (void)end->ArmAt(now + static_cast<uint64_t>((warmup + seconds) * 1e6));
  (void)(*loop)->Run();
  sd_bus_detach_event(bus->get());

  const double wall_s = static_cast<double>(end_usec - start_usec) / 1e6;
  const double cpu_percent = 100.0 * (end_sample.cpu_s - start_sample.cpu_s) / wall_s;
  const double rate_hz = static_cast<double>(listener.latency_ms.size()) / wall_s;
  const double cpu_ms_per_fix =
      1000.0 * (end_sample.cpu_s - start_sample.cpu_s) /
      static_cast<double>(std::max<size_t>(1, listener.latency_ms.size()));
  if (listener.latency_ms.empty()) {
    std::fprintf(stderr, "daemon_bench: no Updated signal in the steady window\n");
    return finish(1);
  }
  const double p50 = Percentile(listener.latency_ms, 0.5);
  const double p90 = Percentile(listener.latency_ms, 0.9);
  const double p99 = Percentile(listener.latency_ms, 0.99);
  const double max = Percentile(listener.latency_ms, 1.0);
  if (json) {
    std::printf(
        "{\"scenario\": \"%s\", \"steady_s\": %.1f, \"fixes\": %zu, \"rate_hz\": %.2f, "
        "\"latency_ms\": {\"median\": %.3f, \"p90\": %.3f, \"p99\": %.3f, \"max\": %.3f}, "
        "\"rss_mb\": {\"after_warmup\": %.1f, \"end\": %.1f, \"peak\": %.1f}, "
        "\"cpu_percent\": %.2f, \"cpu_ms_per_fix\": %.3f, \"load_average\": [%.2f, %.2f]}\n",
        scenario.c_str(), wall_s, listener.latency_ms.size(), rate_hz, p50, p90, p99, max,
        start_sample.rss_mb, end_sample.rss_mb, end_sample.peak_mb, cpu_percent, cpu_ms_per_fix,
        start_load, end_load);
  } else {
    std::printf("rttlocd --backend sim (%s), %.0f s steady after %.0f s warm-up\n",
                scenario.c_str(), wall_s, warmup);
    std::printf("  fixes            %zu (%.2f Hz)\n", listener.latency_ms.size(), rate_hz);
    std::printf("  latency (ms)     median %.3f  p90 %.3f  p99 %.3f  max %.3f\n", p50, p90, p99,
                max);
    std::printf("  RSS (MB)         %.1f after warm-up, %.1f at the end, peak %.1f\n",
                start_sample.rss_mb, end_sample.rss_mb, end_sample.peak_mb);
    std::printf("  CPU              %.2f%% of one core, %.3f ms per fix\n", cpu_percent,
                cpu_ms_per_fix);
    std::printf("  load average     %.2f at the start, %.2f at the end (%ld CPUs)\n", start_load,
                end_load, sysconf(_SC_NPROCESSORS_ONLN));
  }
  status = 0;
  return finish(status);
}
