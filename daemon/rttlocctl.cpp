// rttlocctl: a client of rttlocd that uses only its public D-Bus API (docs/dbus-api.md):
// status, position, watch, aps, offsets (and offsets --forget, --rssi), map. Errors are one line:
// the daemon is absent, access is denied by the bus policy, there is no fix yet.
#include <systemd/sd-bus.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "core/file_io.h"
#include "core/site.h"
#include "core/svg_map.h"
#include "nl80211/range_tool.h"
#include "systemd/bus.h"
#include "systemd/event_loop.h"

namespace rttloc::ctl {
namespace {

using sd::SdBusMessagePtr;
using sd::SdBusPtr;
using Value = std::variant<double, int64_t, uint64_t, bool, std::string>;
using Dict = std::map<std::string, Value>;

constexpr uint64_t kCallTimeoutUsec = 10'000'000;

std::string g_bus_spec = "system";

std::string BusWords() {
  if (g_bus_spec == "system") return "the system bus";
  if (g_bus_spec == "session") return "the session bus";
  return g_bus_spec;
}

// The one place D-Bus errors become sentences.
std::string Describe(const sd_bus_error* error, int r) {
  const std::string name = error && error->name ? error->name : "";
  const std::string message = error && error->message ? error->message : "";
  if (name == "org.freedesktop.DBus.Error.ServiceUnknown" ||
      name == "org.freedesktop.DBus.Error.NameHasNoOwner") {
    return "rttlocd is not running on " + BusWords() + " (nothing owns " + sd::kBusName + ")";
  }
  if (name == "org.freedesktop.DBus.Error.AccessDenied") {
    // The daemon's own check on methods that change state, rather than the bus policy.
    if (message.find("is for root (or rttlocd's own user)") != std::string::npos) {
      return "access denied by rttlocd: " + message;
    }
    return "access denied by " + BusWords() +
           "'s policy: the position is for root and the members of group rttloc" +
           (message.empty() ? "" : " (" + message + ")");
  }
  if (name == sd::kErrorNoFix) return "no position fix yet";
  if (name == "org.freedesktop.DBus.Error.NoReply" ||
      name == "org.freedesktop.DBus.Error.Timeout") {
    return "rttlocd did not answer in time";
  }
  if (!name.empty()) return message.empty() ? name : message + " (" + name + ")";
  return std::string("D-Bus: ") + std::strerror(r < 0 ? -r : r);
}

class Failure {
 public:
  explicit Failure(std::string what) : what_(std::move(what)) {}
  const std::string& what() const { return what_; }

 private:
  std::string what_;
};

SdBusPtr Connect() {
  auto bus = sd::OpenBus(g_bus_spec);
  if (!bus) throw Failure(bus.error().message);
  (void)sd_bus_set_method_call_timeout(bus->get(), kCallTimeoutUsec);
  return std::move(*bus);
}

SdBusMessagePtr Call(sd_bus* bus, const char* path, const char* interface, const char* member,
                     const char* types = nullptr, uint32_t argument = 0) {
  sd::BusErrorHolder error;
  sd_bus_message* reply = nullptr;
  const int r = types ? sd_bus_call_method(bus, sd::kBusName, path, interface, member, error.get(),
                                           &reply, types, argument)
                      : sd_bus_call_method(bus, sd::kBusName, path, interface, member, error.get(),
                                           &reply, "");
  if (r < 0) throw Failure(Describe(error.get(), r));
  return SdBusMessagePtr(reply);
}

// Reads one variant's value (basic types only; anything else is skipped and left unset).
std::optional<Value> ReadVariant(sd_bus_message* m) {
  char type = 0;
  const char* contents = nullptr;
  if (sd_bus_message_peek_type(m, &type, &contents) < 0 || contents == nullptr) return {};
  const std::string sig = contents;
  if (sd_bus_message_enter_container(m, 'v', contents) < 0) return {};
  std::optional<Value> out;
  if (sig == "d") {
    double v;
    if (sd_bus_message_read_basic(m, 'd', &v) >= 0) out = v;
  } else if (sig == "i") {
    int32_t v;
    if (sd_bus_message_read_basic(m, 'i', &v) >= 0) out = static_cast<int64_t>(v);
  } else if (sig == "x") {
    int64_t v;
    if (sd_bus_message_read_basic(m, 'x', &v) >= 0) out = v;
  } else if (sig == "u") {
    uint32_t v;
    if (sd_bus_message_read_basic(m, 'u', &v) >= 0) out = static_cast<uint64_t>(v);
  } else if (sig == "t") {
    uint64_t v;
    if (sd_bus_message_read_basic(m, 't', &v) >= 0) out = v;
  } else if (sig == "b") {
    int v;
    if (sd_bus_message_read_basic(m, 'b', &v) >= 0) out = v != 0;
  } else if (sig == "s" || sig == "o") {
    const char* v;
    if (sd_bus_message_read_basic(m, sig[0], &v) >= 0) out = std::string(v);
  } else if (sig == "(ddd)") {
    double x, y, z;
    if (sd_bus_message_read(m, "(ddd)", &x, &y, &z) >= 0) {
      char buffer[96];
      std::snprintf(buffer, sizeof(buffer), "%.2f,%.2f,%.2f", x, y, z);
      out = std::string(buffer);
    }
  } else {
    sd_bus_message_skip(m, contents);
  }
  sd_bus_message_exit_container(m);
  return out;
}

// a{sv} into a Dict; `arrays` receives the ad entries (the posterior's Values).
Dict ReadDict(sd_bus_message* m, std::map<std::string, std::vector<double>>* arrays = nullptr) {
  Dict dict;
  if (sd_bus_message_enter_container(m, 'a', "{sv}") < 0) throw Failure("malformed reply");
  while (sd_bus_message_enter_container(m, 'e', "sv") > 0) {
    const char* key = nullptr;
    if (sd_bus_message_read_basic(m, 's', &key) < 0) throw Failure("malformed reply");
    char type = 0;
    const char* contents = nullptr;
    sd_bus_message_peek_type(m, &type, &contents);
    if (arrays && contents && std::string(contents) == "ad") {
      sd_bus_message_enter_container(m, 'v', "ad");
      const void* data = nullptr;
      size_t size = 0;
      if (sd_bus_message_read_array(m, 'd', &data, &size) >= 0) {
        const double* values = static_cast<const double*>(data);
        (*arrays)[key].assign(values, values + size / sizeof(double));
      }
      sd_bus_message_exit_container(m);
    } else if (std::optional<Value> value = ReadVariant(m)) {
      dict[key] = *value;
    }
    sd_bus_message_exit_container(m);
  }
  sd_bus_message_exit_container(m);
  return dict;
}

double Number(const Dict& dict, const std::string& key, double otherwise = NAN) {
  auto it = dict.find(key);
  if (it == dict.end()) return otherwise;
  if (auto* d = std::get_if<double>(&it->second)) return *d;
  if (auto* i = std::get_if<int64_t>(&it->second)) return static_cast<double>(*i);
  if (auto* u = std::get_if<uint64_t>(&it->second)) return static_cast<double>(*u);
  if (auto* b = std::get_if<bool>(&it->second)) return *b ? 1 : 0;
  return otherwise;
}

std::string Text(const Dict& dict, const std::string& key) {
  auto it = dict.find(key);
  if (it == dict.end()) return "";
  if (auto* s = std::get_if<std::string>(&it->second)) return *s;
  return "";
}

bool Known(double value) { return std::isfinite(value) && value != -DBL_MAX; }

Dict GetAll(sd_bus* bus, const char* path, const char* interface) {
  sd::BusErrorHolder error;
  sd_bus_message* reply = nullptr;
  const int r = sd_bus_call_method(bus, sd::kBusName, path, "org.freedesktop.DBus.Properties",
                                   "GetAll", error.get(), &reply, "s", interface);
  if (r < 0) throw Failure(Describe(error.get(), r));
  SdBusMessagePtr owned(reply);
  return ReadDict(reply);
}

// Every object below the root with its interfaces' properties: path -> interface -> Dict.
std::map<std::string, std::map<std::string, Dict>> ManagedObjects(sd_bus* bus) {
  SdBusMessagePtr reply =
      Call(bus, sd::kRootPath, "org.freedesktop.DBus.ObjectManager", "GetManagedObjects");
  sd_bus_message* m = reply.get();
  std::map<std::string, std::map<std::string, Dict>> objects;
  if (sd_bus_message_enter_container(m, 'a', "{oa{sa{sv}}}") < 0) throw Failure("malformed reply");
  while (sd_bus_message_enter_container(m, 'e', "oa{sa{sv}}") > 0) {
    const char* path = nullptr;
    sd_bus_message_read_basic(m, 'o', &path);
    sd_bus_message_enter_container(m, 'a', "{sa{sv}}");
    while (sd_bus_message_enter_container(m, 'e', "sa{sv}") > 0) {
      const char* interface = nullptr;
      sd_bus_message_read_basic(m, 's', &interface);
      objects[path][interface] = ReadDict(m);
      sd_bus_message_exit_container(m);
    }
    sd_bus_message_exit_container(m);
    sd_bus_message_exit_container(m);
  }
  return objects;
}

std::string LocalTime(uint64_t usec, bool with_date) {
  const time_t seconds = static_cast<time_t>(usec / 1'000'000);
  struct tm tm {};
  localtime_r(&seconds, &tm);
  char buffer[64];
  std::strftime(buffer, sizeof(buffer), with_date ? "%Y-%m-%d %H:%M:%S" : "%H:%M:%S", &tm);
  char out[80];
  std::snprintf(out, sizeof(out), "%s.%03u", buffer, static_cast<unsigned>(usec / 1000 % 1000));
  return out;
}

uint64_t NowRealtimeUsec() { return sd::ClockUsec(CLOCK_REALTIME); }

nlohmann::json ToJson(const Dict& dict) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& entry : dict) {
    const std::string& key = entry.first;  // not a structured binding: lambdas capture it
    std::visit(
        [&](const auto& v) {
          using T = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<T, double>) {
            out[key] = Known(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
          } else {
            out[key] = v;
          }
        },
        entry.second);
  }
  return out;
}

// One line per fix: time, x, y, level, accuracy, APs used (and the error against the truth when a
// simulation or recording knows it).
std::string FixLine(const Dict& fix) {
  char line[256];
  std::snprintf(line, sizeof(line), "%s x=%.2f y=%.2f level=%d accuracy=%.2f aps=%d",
                LocalTime(static_cast<uint64_t>(Number(fix, "TimestampUSec", 0)), false).c_str(),
                Number(fix, "X"), Number(fix, "Y"), static_cast<int>(Number(fix, "Level", 0)),
                Number(fix, "Accuracy"), static_cast<int>(Number(fix, "UsedAps", 0)));
  std::string out = line;
  if (Known(Number(fix, "ErrorMeters"))) {
    std::snprintf(line, sizeof(line), " error=%.2f", Number(fix, "ErrorMeters"));
    out += line;
  }
  return out;
}

int Status() {
  SdBusPtr bus = Connect();
  const Dict manager = GetAll(bus.get(), sd::kRootPath, sd::kManagerInterface);
  std::printf("rttlocd %s on %s\n", Text(manager, "Version").c_str(), BusWords().c_str());
  std::string state = Text(manager, "State");
  if (!Text(manager, "StateReason").empty()) state += " (" + Text(manager, "StateReason") + ")";
  std::printf("  State:    %s\n", state.c_str());
  std::printf("  Backend:  %s\n", Text(manager, "Backend").c_str());
  std::printf("  Site:     %s%s\n", Text(manager, "SiteName").c_str(),
              Number(manager, "Georeferenced", 0) ? " (georeferenced)" : "");
  if (const std::string identity = Text(manager, "DeviceIdentity"); !identity.empty()) {
    std::printf("  Radio:    %s (learned offsets are kept for it)\n", identity.c_str());
  }
  if (Number(manager, "ScanLevelsOnly", 0)) {
    std::printf("  Ranging:  none: positions come from scan levels alone, coarsely\n");
  }
  if (const std::string nmea = Text(manager, "NmeaSocket"); !nmea.empty()) {
    const auto clients = static_cast<int>(Number(manager, "NmeaClients", 0));
    std::printf("  NMEA:     %s, %d client%s\n", nmea.c_str(), clients, clients == 1 ? "" : "s");
  }
  const auto objects = ManagedObjects(bus.get());
  std::map<std::string, int> states;
  int devices = 0;
  for (const auto& [path, interfaces] : objects) {
    if (auto it = interfaces.find(sd::kAccessPointInterface); it != interfaces.end()) {
      ++states[Text(it->second, "State")];
    }
    if (interfaces.count(sd::kDeviceInterface)) ++devices;
  }
  std::string aps;
  int total = 0;
  for (const auto& [name, count] : states) {
    aps += (aps.empty() ? "" : ", ") + std::to_string(count) + " " + name;
    total += count;
  }
  std::printf("  APs:      %d in view%s%s\n", total, aps.empty() ? "" : ": ", aps.c_str());
  if (devices > 0) std::printf("  Devices:  %d\n", devices);
  const Dict position = GetAll(bus.get(), sd::kPositionPath, sd::kPositionInterface);
  const uint64_t t = static_cast<uint64_t>(Number(position, "TimestampUSec", 0));
  if (t == 0) {
    std::printf("  Position: no fix yet\n");
  } else {
    const double age_s = (static_cast<double>(NowRealtimeUsec()) - static_cast<double>(t)) / 1e6;
    std::printf("  Position: x %.2f m, y %.2f m, level %d, +-%.1f m (%.1f s ago)\n",
                Number(position, "X"), Number(position, "Y"),
                static_cast<int>(Number(position, "Level", 0)), Number(position, "Accuracy"),
                age_s);
    if (Known(Number(position, "Latitude"))) {
      std::printf("            %.7f, %.7f\n", Number(position, "Latitude"),
                  Number(position, "Longitude"));
    }
  }
  return 0;
}

int Position(bool json) {
  SdBusPtr bus = Connect();
  SdBusMessagePtr reply = Call(bus.get(), sd::kRootPath, sd::kManagerInterface, "GetPosition");
  const Dict fix = ReadDict(reply.get());
  if (json) {
    std::printf("%s\n", ToJson(fix).dump().c_str());
    return 0;
  }
  std::printf("time      %s\n",
              LocalTime(static_cast<uint64_t>(Number(fix, "TimestampUSec", 0)), true).c_str());
  std::printf("x         %.2f m\ny         %.2f m\nz         %.2f m\n", Number(fix, "X"),
              Number(fix, "Y"), Number(fix, "Z"));
  std::printf("level     %d\naccuracy  %.2f m (68%%)\naps       %d\n",
              static_cast<int>(Number(fix, "Level", 0)), Number(fix, "Accuracy"),
              static_cast<int>(Number(fix, "UsedAps", 0)));
  if (Known(Number(fix, "Latitude"))) {
    std::printf("latitude  %.7f\nlongitude %.7f\n", Number(fix, "Latitude"),
                Number(fix, "Longitude"));
  }
  if (Known(Number(fix, "Altitude"))) std::printf("altitude  %.2f m\n", Number(fix, "Altitude"));
  if (Known(Number(fix, "ErrorMeters"))) {
    std::printf("truth     %.2f, %.2f (error %.2f m)\n", Number(fix, "TruthX"),
                Number(fix, "TruthY"), Number(fix, "ErrorMeters"));
  }
  return 0;
}

int Aps() {
  SdBusPtr bus = Connect();
  const auto objects = ManagedObjects(bus.get());
  std::printf("%-17s %-8s %-8s %5s %-14s %9s %10s %8s\n", "ADDRESS", "ID", "BAND", "MHZ", "STATE",
              "RANGE_M", "OFFSET_M", "SEEN_S");
  const double now_us = static_cast<double>(NowRealtimeUsec());
  int count = 0;
  for (const auto& [path, interfaces] : objects) {
    auto it = interfaces.find(sd::kAccessPointInterface);
    if (it == interfaces.end()) continue;
    const Dict& ap = it->second;
    const double range = Number(ap, "LastRangeMeters");
    const double offset = Number(ap, "OffsetMeters");
    const double seen = Number(ap, "LastSeenUSec", 0);
    char range_text[32] = "-", offset_text[32] = "-", seen_text[32] = "-";
    if (Known(range)) std::snprintf(range_text, sizeof(range_text), "%.2f", range);
    if (Known(offset)) std::snprintf(offset_text, sizeof(offset_text), "%.2f", offset);
    if (seen > 0) std::snprintf(seen_text, sizeof(seen_text), "%.1f", (now_us - seen) / 1e6);
    const std::string band = Text(ap, "Band").empty() ? "-" : Text(ap, "Band");
    std::printf("%-17s %-8s %-8s %5d %-14s %9s %10s %8s\n", Text(ap, "Address").c_str(),
                Text(ap, "Id").c_str(), band.c_str(),
                static_cast<int>(Number(ap, "FrequencyMHz", 0)), Text(ap, "State").c_str(),
                range_text, offset_text, seen_text);
    ++count;
  }
  if (count == 0) std::printf("(no access point in view)\n");
  return 0;
}

// offsets --forget: ForgetOffsets, and what it did.
int ForgetOffsets() {
  SdBusPtr bus = Connect();
  SdBusMessagePtr reply = Call(bus.get(), sd::kRootPath, sd::kManagerInterface, "ForgetOffsets");
  uint32_t forgotten = 0;
  if (sd_bus_message_read(reply.get(), "u", &forgotten) < 0) {
    throw Failure("malformed ForgetOffsets reply");
  }
  std::printf("forgot %u learned offsets: learning starts again from the next ranges\n", forgotten);
  return 0;
}

// offsets: GetOffsets as a table, or as a JSON array with the same columns.
int Offsets(bool json) {
  SdBusPtr bus = Connect();
  SdBusMessagePtr reply = Call(bus.get(), sd::kRootPath, sd::kManagerInterface, "GetOffsets");
  sd_bus_message* m = reply.get();
  struct Row {
    std::string oui, band, mode, source;
    double offset_m, sd_m;
    uint64_t n;
    uint32_t places;
    bool mismatch;
  };
  std::vector<Row> rows;
  if (sd_bus_message_enter_container(m, 'a', "(sssddtusb)") < 0) throw Failure("malformed reply");
  for (;;) {
    const char *oui = nullptr, *band = nullptr, *mode = nullptr, *source = nullptr;
    double offset_m = 0, sd_m = 0;
    uint64_t n = 0;
    uint32_t places = 0;
    int mismatch = 0;
    const int r = sd_bus_message_read(m, "(sssddtusb)", &oui, &band, &mode, &offset_m, &sd_m, &n,
                                      &places, &source, &mismatch);
    if (r < 0) throw Failure("malformed GetOffsets reply");
    if (r == 0) break;
    rows.push_back({oui, band, mode, source, offset_m, sd_m, n, places, mismatch != 0});
  }
  sd_bus_message_exit_container(m);
  if (json) {
    nlohmann::json out = nlohmann::json::array();
    for (const Row& row : rows) {
      out.push_back({{"oui", row.oui},
                     {"band", row.band},
                     {"mode", row.mode},
                     {"offset_m", row.offset_m},
                     {"sd_m", row.sd_m},
                     {"n", row.n},
                     {"places", row.places},
                     {"source", row.source},
                     {"mismatch", row.mismatch}});
    }
    std::printf("%s\n", out.dump().c_str());
    return 0;
  }
  std::printf("%-8s %-7s %-9s %10s %7s %7s %6s %-11s %s\n", "OUI", "BAND", "MODE", "OFFSET_M",
              "SD_M", "N", "PLACES", "SOURCE", "MISMATCH");
  for (const Row& row : rows) {
    std::printf("%-8s %-7s %-9s %10.2f %7.2f %7llu %6u %-11s %s\n", row.oui.c_str(),
                row.band.c_str(), row.mode.c_str(), row.offset_m, row.sd_m,
                static_cast<unsigned long long>(row.n), row.places, row.source.c_str(),
                row.mismatch ? "yes" : "no");
  }
  if (rows.empty()) std::printf("(no offset known yet)\n");
  return 0;
}

// offsets --rssi: GetRssiLevels as a table, or as a JSON array with the state file's keys.
int RssiLevels(bool json) {
  SdBusPtr bus = Connect();
  SdBusMessagePtr reply = Call(bus.get(), sd::kRootPath, sd::kManagerInterface, "GetRssiLevels");
  sd_bus_message* m = reply.get();
  struct Row {
    std::string ap, band;
    double p0_dbm, sd_db;
    uint64_t n;
  };
  std::vector<Row> rows;
  if (sd_bus_message_enter_container(m, 'a', "(ssddt)") < 0) throw Failure("malformed reply");
  for (;;) {
    const char *ap = nullptr, *band = nullptr;
    double p0_dbm = 0, sd_db = 0;
    uint64_t n = 0;
    const int r = sd_bus_message_read(m, "(ssddt)", &ap, &band, &p0_dbm, &sd_db, &n);
    if (r < 0) throw Failure("malformed GetRssiLevels reply");
    if (r == 0) break;
    rows.push_back({ap, band, p0_dbm, sd_db, n});
  }
  sd_bus_message_exit_container(m);
  if (json) {
    nlohmann::json out = nlohmann::json::array();
    for (const Row& row : rows) {
      out.push_back({{"ap", row.ap},
                     {"band", row.band},
                     {"p0_dbm", row.p0_dbm},
                     {"sd_db", row.sd_db},
                     {"n", row.n}});
    }
    std::printf("%s\n", out.dump().c_str());
    return 0;
  }
  std::printf("%-16s %-7s %8s %6s %7s\n", "AP", "BAND", "P0_DBM", "SD_DB", "N");
  for (const Row& row : rows) {
    std::printf("%-16s %-7s %8.2f %6.2f %7llu\n", row.ap.c_str(), row.band.c_str(), row.p0_dbm,
                row.sd_db, static_cast<unsigned long long>(row.n));
  }
  if (rows.empty()) std::printf("(no level learned yet: the RSSI model's priors are in use)\n");
  return 0;
}

int Map(const std::string& svg_path, uint32_t max_cells) {
  SdBusPtr bus = Connect();
  SdBusMessagePtr site_reply = Call(bus.get(), sd::kRootPath, sd::kManagerInterface, "GetSite");
  const char* site_json = nullptr;
  if (sd_bus_message_read_basic(site_reply.get(), 's', &site_json) < 0) {
    throw Failure("malformed GetSite reply");
  }
  auto site = core::ParseSite(site_json, "GetSite");
  if (!site) throw Failure(site.error().ToString());
  SdBusMessagePtr grid_reply =
      Call(bus.get(), sd::kRootPath, sd::kManagerInterface, "GetPosterior", "u", max_cells);
  std::map<std::string, std::vector<double>> arrays;
  const Dict grid = ReadDict(grid_reply.get(), &arrays);

  core::MapPicture picture;
  picture.site = &*site;
  picture.level = static_cast<int>(Number(grid, "Level", 0));
  core::Heatmap heatmap;
  heatmap.origin_m = {Number(grid, "OriginX", 0), Number(grid, "OriginY", 0)};
  heatmap.cell_m = Number(grid, "CellMeters", 1);
  heatmap.nx = static_cast<int>(Number(grid, "Width", 0));
  heatmap.ny = static_cast<int>(Number(grid, "Height", 0));
  for (double v : arrays["Values"]) heatmap.values.push_back(static_cast<float>(v));
  picture.heatmap = std::move(heatmap);

  std::optional<Dict> fix;
  try {
    SdBusMessagePtr reply = Call(bus.get(), sd::kRootPath, sd::kManagerInterface, "GetPosition");
    fix = ReadDict(reply.get());
  } catch (const Failure&) {
    // No fix yet: the map shows the (uniform) posterior alone.
  }
  std::string when = "no fix yet";
  if (fix) {
    picture.estimate_m = Eigen::Vector2d(Number(*fix, "X"), Number(*fix, "Y"));
    picture.accuracy_m = Number(*fix, "Accuracy", 0);
    if (Known(Number(*fix, "TruthX"))) {
      picture.truth_m = Eigen::Vector2d(Number(*fix, "TruthX"), Number(*fix, "TruthY"));
    }
    when = LocalTime(static_cast<uint64_t>(Number(*fix, "TimestampUSec", 0)), true);
  }
  // The site's APs, coloured by what the daemon says of their BSSIDs (the best state wins).
  std::map<std::string, core::ApMarkerState> by_id;
  for (const auto& [path, interfaces] : ManagedObjects(bus.get())) {
    auto it = interfaces.find(sd::kAccessPointInterface);
    if (it == interfaces.end()) continue;
    const std::string state = Text(it->second, "State");
    const core::ApMarkerState marker = state == "responding" ? core::ApMarkerState::kResponding
                                       : state == "not-responding"
                                           ? core::ApMarkerState::kRangedSilent
                                           : core::ApMarkerState::kKnownNotSelected;
    auto [entry, inserted] = by_id.emplace(Text(it->second, "Id"), marker);
    if (!inserted && static_cast<int>(marker) < static_cast<int>(entry->second)) {
      entry->second = marker;
    }
  }
  for (const core::SiteAp& ap : site->aps) {
    if (ap.level != picture.level) continue;
    auto it = by_id.find(ap.id);
    picture.aps.push_back(
        core::ApMarker{ap.position.head<2>(), ap.id,
                       it == by_id.end() ? core::ApMarkerState::kKnownNotSelected : it->second});
  }
  picture.title = site->name + " - " + when;
  auto written = core::WriteFileText(svg_path, core::RenderSvg(picture));
  if (!written) throw Failure(written.error().ToString());
  std::printf("wrote %s (%dx%d cells of %.2f m, level %d)\n", svg_path.c_str(), picture.heatmap->nx,
              picture.heatmap->ny, picture.heatmap->cell_m, picture.level);
  return 0;
}

// watch: prints each Updated signal; follows the daemon across restarts (NameOwnerChanged) and
// ends cleanly on SIGINT/SIGTERM.
struct Watcher {
  bool json = false;
  bool present = false;
  size_t lines = 0;
  std::unique_ptr<sd::EventLoop> loop;

  static int OnUpdated(sd_bus_message* m, void* userdata, sd_bus_error*) {
    auto* w = static_cast<Watcher*>(userdata);
    try {
      const Dict fix = ReadDict(m);
      const std::string line = w->json ? ToJson(fix).dump() : FixLine(fix);
      std::printf("%s\n", line.c_str());
      std::fflush(stdout);
      ++w->lines;
    } catch (const Failure& failure) {
      std::fprintf(stderr, "rttlocctl: %s, ignoring\n", failure.what().c_str());
    }
    return 0;
  }

  static int OnOwnerChanged(sd_bus_message* m, void* userdata, sd_bus_error*) {
    auto* w = static_cast<Watcher*>(userdata);
    const char *name = nullptr, *old_owner = nullptr, *new_owner = nullptr;
    if (sd_bus_message_read(m, "sss", &name, &old_owner, &new_owner) < 0) return 0;
    if (std::string(name) != sd::kBusName) return 0;
    const bool present = new_owner && *new_owner;
    if (present && !w->present) std::fprintf(stderr, "rttlocctl: rttlocd is back\n");
    if (!present && w->present) {
      std::fprintf(stderr, "rttlocctl: rttlocd has gone; waiting for it to come back\n");
    }
    w->present = present;
    return 0;
  }
};

int Watch(bool json) {
  SdBusPtr bus = Connect();
  Watcher watcher;
  watcher.json = json;
  auto loop = sd::EventLoop::Create();
  if (!loop) throw Failure(loop.error().ToString());
  watcher.loop = std::move(*loop);
  sd::EventLoop& event_loop = *watcher.loop;
  auto sigint = event_loop.AddSignal(SIGINT, [&] { event_loop.Exit(0); });
  auto sigterm = event_loop.AddSignal(SIGTERM, [&] { event_loop.Exit(0); });
  if (!sigint || !sigterm) throw Failure("cannot watch signals");
  sd_bus_slot* updated = nullptr;
  sd_bus_slot* owner = nullptr;
  int r = sd_bus_match_signal(bus.get(), &updated, sd::kBusName, sd::kPositionPath,
                              sd::kPositionInterface, "Updated", Watcher::OnUpdated, &watcher);
  if (r < 0) throw Failure(Describe(nullptr, r));
  sd::SdBusSlotPtr updated_slot(updated);
  const std::string owner_rule =
      std::string(
          "type='signal',sender='org.freedesktop.DBus',interface='org.freedesktop.DBus',"
          "member='NameOwnerChanged',arg0='") +
      sd::kBusName + "'";
  r = sd_bus_add_match(bus.get(), &owner, owner_rule.c_str(), Watcher::OnOwnerChanged, &watcher);
  if (r < 0) throw Failure(Describe(nullptr, r));
  sd::SdBusSlotPtr owner_slot(owner);
  // Access is checked now: a denied client would otherwise wait for signals that never come.
  sd::BusErrorHolder error;
  sd_bus_message* reply = nullptr;
  r = sd_bus_get_property(bus.get(), sd::kBusName, sd::kRootPath, sd::kManagerInterface, "State",
                          error.get(), &reply, "s");
  SdBusMessagePtr owned(reply);
  if (r < 0) {
    const std::string name = error.get()->name ? error.get()->name : "";
    if (name != "org.freedesktop.DBus.Error.ServiceUnknown" &&
        name != "org.freedesktop.DBus.Error.NameHasNoOwner") {
      throw Failure(Describe(error.get(), r));
    }
    std::fprintf(stderr, "rttlocctl: rttlocd is not running on %s; waiting for it\n",
                 BusWords().c_str());
  } else {
    watcher.present = true;
  }
  r = sd_bus_attach_event(bus.get(), event_loop.get(), 0);
  if (r < 0) throw Failure(Describe(nullptr, r));
  auto code = event_loop.Run();
  sd_bus_detach_event(bus.get());
  return code ? *code : 1;
}

}  // namespace
}  // namespace rttloc::ctl

int main(int argc, char** argv) {
  using namespace rttloc::ctl;
  CLI::App app{"rttlocctl: ask rttlocd (org.rttloc.Locator1 on D-Bus) where this device is"};
  app.require_subcommand(1);
  app.add_option("--bus", g_bus_spec, "system (default), session or a D-Bus address");
  CLI::App* status = app.add_subcommand("status", "the daemon's state, site, APs and last fix");
  CLI::App* position = app.add_subcommand("position", "the current position");
  bool json = false;
  position->add_flag("--json", json, "one JSON object (GetPosition's keys)");
  CLI::App* watch = app.add_subcommand("watch", "one line per fix until Ctrl-C");
  bool watch_json = false;
  watch->add_flag("--json", watch_json, "one JSON object per fix");
  CLI::App* aps = app.add_subcommand("aps", "the access points in view and their states");
  CLI::App* offsets =
      app.add_subcommand("offsets", "the range offsets in use: the site's and the learned ones");
  bool offsets_json = false;
  offsets->add_flag("--json", offsets_json, "one JSON array of objects");
  bool offsets_forget = false;
  offsets
      ->add_flag("--forget", offsets_forget,
                 "forget every learned offset, in rttlocd and its state file (root or rttlocd's "
                 "user)")
      ->excludes(offsets->get_option("--json"));
  bool offsets_rssi = false;
  offsets
      ->add_flag("--rssi", offsets_rssi,
                 "the RSSI model's learned levels at 1 m (P0) per AP and band instead; \"*\" is "
                 "a band's common one")
      ->excludes(offsets->get_option("--forget"));
  CLI::App* map = app.add_subcommand("map", "draw the posterior as an SVG heat map");
  std::string svg;
  uint32_t max_cells = 40'000;
  map->add_option("--svg", svg, "the SVG file to write")->required();
  map->add_option("--max-cells", max_cells, "at most this many cells")
      ->check(CLI::Range(1u, 10'000'000u));
  CLI::App* range = app.add_subcommand(
      "range",
      "range once to the given BSSIDs through nl80211 (needs CAP_NET_ADMIN; not via rttlocd)");
  std::vector<std::string> range_bssids;
  std::string range_interface;
  int range_burst = 2;
  range->add_option("bssid", range_bssids, "BSSIDs to range to")->required();
  range->add_option("--interface", range_interface, "Wi-Fi interface (default: the first able)");
  range->add_option("--burst", range_burst, "FTM frames per burst")->check(CLI::Range(1, 31));
  CLI11_PARSE(app, argc, argv);
  try {
    if (*status) return Status();
    if (*position) return Position(json);
    if (*watch) return Watch(watch_json);
    if (*aps) return Aps();
    if (*offsets) {
      if (offsets_forget) return ForgetOffsets();
      return offsets_rssi ? RssiLevels(offsets_json) : Offsets(offsets_json);
    }
    if (*map) return Map(svg, max_cells);
    if (*range)
      return rttloc::nl80211::RangeCommand(range_interface, range_bssids, range_burst, stdout,
                                           stderr);
  } catch (const Failure& failure) {
    std::fprintf(stderr, "rttlocctl: %s\n", failure.what().c_str());
    return 1;
  }
  return 2;
}
