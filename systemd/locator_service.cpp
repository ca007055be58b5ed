#include "systemd/locator_service.h"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <exception>

#include "systemd/bus.h"
#include "systemd/log.h"

namespace rttloc::sd {

using core::ErrorCode;
using core::MakeError;
using core::Result;

namespace {

// sd-bus calls these with the service (or an object's record) as userdata. Exceptions must not
// cross back into libsystemd: each trampoline catches everything and answers with Failed.
template <typename F>
int Guard(sd_bus_error* error, F&& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    Log(LogLevel::kError, "D-Bus handler failed: %s", e.what());
    return sd_bus_error_set(error, kErrorFailed, e.what());
  } catch (...) {
    Log(LogLevel::kError, "D-Bus handler failed with an unknown exception");
    return sd_bus_error_set(error, kErrorFailed, "internal error");
  }
}

int AppendDouble(sd_bus_message* m, const char* key, double value) {
  return sd_bus_message_append(m, "{sv}", key, "d", value);
}

// The a{sv} of GetPosition and Updated: DESIGN.md sec. 6's keys, then what only simulations and
// recordings know. Clients must ignore keys they do not know.
int AppendFixDict(sd_bus_message* m, const PositionFix& fix) {
  int r = sd_bus_message_open_container(m, 'a', "{sv}");
  if (r < 0) return r;
  if ((r = AppendDouble(m, "X", fix.x_m)) < 0) return r;
  if ((r = AppendDouble(m, "Y", fix.y_m)) < 0) return r;
  if ((r = AppendDouble(m, "Z", fix.z_m)) < 0) return r;
  if ((r = sd_bus_message_append(m, "{sv}", "Level", "i", static_cast<int32_t>(fix.level))) < 0) {
    return r;
  }
  if ((r = AppendDouble(m, "Accuracy", fix.accuracy_m)) < 0) return r;
  if ((r = AppendDouble(m, "Latitude", fix.latitude_deg)) < 0) return r;
  if ((r = AppendDouble(m, "Longitude", fix.longitude_deg)) < 0) return r;
  if ((r = AppendDouble(m, "Altitude", fix.altitude_m)) < 0) return r;
  if ((r = sd_bus_message_append(m, "{sv}", "TimestampUSec", "t", fix.timestamp_usec)) < 0) {
    return r;
  }
  if ((r = sd_bus_message_append(m, "{sv}", "UsedAps", "u", fix.used_aps)) < 0) return r;
  if (fix.source_time_s && (r = AppendDouble(m, "SourceTimeSec", *fix.source_time_s)) < 0) {
    return r;
  }
  if (fix.truth) {
    if ((r = AppendDouble(m, "TruthX", fix.truth->x_m)) < 0) return r;
    if ((r = AppendDouble(m, "TruthY", fix.truth->y_m)) < 0) return r;
    if ((r = sd_bus_message_append(m, "{sv}", "TruthLevel", "i",
                                   static_cast<int32_t>(fix.truth->level))) < 0) {
      return r;
    }
    if ((r = AppendDouble(m, "ErrorMeters", fix.truth->error_m)) < 0) return r;
  }
  return sd_bus_message_close_container(m);
}

const PositionFix& FixOrUnknown(const std::optional<PositionFix>& fix) {
  static const PositionFix kNone = [] {
    PositionFix none;
    none.x_m = none.y_m = none.z_m = none.accuracy_m = kUnknown;
    return none;
  }();
  return fix ? *fix : kNone;
}

// The last element of `path` below `prefix`, or empty when `path` is not directly below it.
std::string ChildName(const char* path, const char* prefix) {
  const size_t n = std::strlen(prefix);
  if (std::strncmp(path, prefix, n) != 0 || path[n] != '/') return {};
  std::string name(path + n + 1);
  if (name.empty() || name.find('/') != std::string::npos) return {};
  return name;
}

// An "as" value.
int AppendStrings(sd_bus_message* m, const std::vector<std::string>& items) {
  int r = sd_bus_message_open_container(m, 'a', "s");
  if (r < 0) return r;
  for (const std::string& item : items) {
    if ((r = sd_bus_message_append(m, "s", item.c_str())) < 0) return r;
  }
  return sd_bus_message_close_container(m);
}

// A NULL-terminated, malloc'd string vector, as node enumerators return (sd-bus frees it).
char** MakeStrv(const std::vector<std::string>& items) {
  char** strv = static_cast<char**>(std::calloc(items.size() + 1, sizeof(char*)));
  if (strv == nullptr) return nullptr;
  for (size_t i = 0; i < items.size(); ++i) {
    strv[i] = strdup(items[i].c_str());
    if (strv[i] == nullptr) {
      for (size_t j = 0; j < i; ++j) std::free(strv[j]);
      std::free(strv);
      return nullptr;
    }
  }
  return strv;
}

template <typename T>
void AddIfChanged(std::set<std::string>& changed, const char* name, const T& before,
                  const T& after) {
  if (!(before == after)) changed.insert(name);
}

// Replies to `call` with an array of `element` structs, one per item, each appended by
// `append(reply, item)`.
template <typename T, typename Append>
int ReplyWithArray(sd_bus_message* call, const char* element, const std::vector<T>& items,
                   Append append) {
  sd_bus_message* reply = nullptr;
  int r = sd_bus_message_new_method_return(call, &reply);
  if (r < 0) return r;
  SdBusMessagePtr owned(reply);
  if ((r = sd_bus_message_open_container(reply, 'a', element)) < 0) return r;
  for (const T& item : items) {
    if ((r = append(reply, item)) < 0) return r;
  }
  if ((r = sd_bus_message_close_container(reply)) < 0) return r;
  return sd_bus_send(nullptr, reply, nullptr);
}

}  // namespace

// Everything sd-bus calls back into; a friend in all but name.
struct LocatorService::Access {
  static LocatorService& Of(void* userdata) { return *static_cast<LocatorService*>(userdata); }

  static int ManagerProperty(sd_bus*, const char*, const char*, const char* property,
                             sd_bus_message* reply, void* userdata, sd_bus_error* error) {
    return Guard(error, [&] {
      const LocatorService& s = Of(userdata);
      const std::string name = property;
      if (name == "Version") return sd_bus_message_append(reply, "s", s.version_.c_str());
      if (name == "State") return sd_bus_message_append(reply, "s", s.manager_.state.c_str());
      if (name == "StateReason") {
        return sd_bus_message_append(reply, "s", s.manager_.state_reason.c_str());
      }
      if (name == "Backend") return sd_bus_message_append(reply, "s", s.manager_.backend.c_str());
      if (name == "SiteName") {
        return sd_bus_message_append(reply, "s", s.manager_.site_name.c_str());
      }
      if (name == "Georeferenced") {
        return sd_bus_message_append(reply, "b", static_cast<int>(s.manager_.georeferenced));
      }
      if (name == "DeviceIdentity") {
        return sd_bus_message_append(reply, "s", s.manager_.device_identity.c_str());
      }
      if (name == "ScanLevelsOnly") {
        return sd_bus_message_append(reply, "b", static_cast<int>(s.manager_.scan_levels_only));
      }
      if (name == "NmeaSocket") {
        return sd_bus_message_append(reply, "s", s.manager_.nmea_socket.c_str());
      }
      if (name == "NmeaClients") return sd_bus_message_append(reply, "u", s.manager_.nmea_clients);
      return sd_bus_error_setf(error, kErrorInvalidArgs, "no property %s", property);
    });
  }

  static int PositionProperty(sd_bus*, const char*, const char*, const char* property,
                              sd_bus_message* reply, void* userdata, sd_bus_error* error) {
    return Guard(error, [&] {
      const PositionFix& f = FixOrUnknown(Of(userdata).fix_);
      const std::string name = property;
      if (name == "Fix") {
        return sd_bus_message_append(reply, "(tdddiddddu)", f.timestamp_usec, f.x_m, f.y_m, f.z_m,
                                     static_cast<int32_t>(f.level), f.accuracy_m, f.latitude_deg,
                                     f.longitude_deg, f.altitude_m, f.used_aps);
      }
      if (name == "X") return sd_bus_message_append(reply, "d", f.x_m);
      if (name == "Y") return sd_bus_message_append(reply, "d", f.y_m);
      if (name == "Z") return sd_bus_message_append(reply, "d", f.z_m);
      if (name == "Level") return sd_bus_message_append(reply, "i", static_cast<int32_t>(f.level));
      if (name == "Accuracy") return sd_bus_message_append(reply, "d", f.accuracy_m);
      if (name == "Latitude") return sd_bus_message_append(reply, "d", f.latitude_deg);
      if (name == "Longitude") return sd_bus_message_append(reply, "d", f.longitude_deg);
      if (name == "Altitude") return sd_bus_message_append(reply, "d", f.altitude_m);
      if (name == "TimestampUSec") return sd_bus_message_append(reply, "t", f.timestamp_usec);
      return sd_bus_error_setf(error, kErrorInvalidArgs, "no property %s", property);
    });
  }

  static int AccessPointProperty(sd_bus*, const char*, const char*, const char* property,
                                 sd_bus_message* reply, void* userdata, sd_bus_error* error) {
    return Guard(error, [&] {
      const AccessPointInfo& ap = *static_cast<const AccessPointInfo*>(userdata);
      const std::string name = property;
      if (name == "Address") return sd_bus_message_append(reply, "s", ap.address.c_str());
      if (name == "Id") return sd_bus_message_append(reply, "s", ap.id.c_str());
      if (name == "FrequencyMHz") return sd_bus_message_append(reply, "u", ap.frequency_mhz);
      if (name == "Position") {
        return sd_bus_message_append(reply, "(ddd)", ap.x_m, ap.y_m, ap.z_m);
      }
      if (name == "Level") return sd_bus_message_append(reply, "i", static_cast<int32_t>(ap.level));
      if (name == "Band") return sd_bus_message_append(reply, "s", ap.band.c_str());
      if (name == "OffsetMeters") return sd_bus_message_append(reply, "d", ap.offset_m);
      if (name == "OffsetSource") {
        return sd_bus_message_append(reply, "s", ap.offset_source.c_str());
      }
      if (name == "LastSeenUSec") return sd_bus_message_append(reply, "t", ap.last_seen_usec);
      if (name == "LastRangeMeters") return sd_bus_message_append(reply, "d", ap.last_range_m);
      if (name == "State") return sd_bus_message_append(reply, "s", ap.state.c_str());
      return sd_bus_error_setf(error, kErrorInvalidArgs, "no property %s", property);
    });
  }

  static int DeviceProperty(sd_bus*, const char*, const char*, const char* property,
                            sd_bus_message* reply, void* userdata, sd_bus_error* error) {
    return Guard(error, [&] {
      const core::DeviceInfo& d = *static_cast<const core::DeviceInfo*>(userdata);
      const std::string name = property;
      if (name == "Name") return sd_bus_message_append(reply, "s", d.name.c_str());
      if (name == "Address") {
        return sd_bus_message_append(reply, "s", d.address.ToString().c_str());
      }
      if (name == "Wiphy") return sd_bus_message_append(reply, "u", d.wiphy);
      if (name == "FtmInitiator") {
        return sd_bus_message_append(reply, "b", static_cast<int>(d.ftm_initiator));
      }
      if (name == "MaxPeers") return sd_bus_message_append(reply, "u", d.max_peers);
      if (name == "Bandwidths") return AppendStrings(reply, d.bandwidths);
      if (name == "RangingModes") return AppendStrings(reply, d.ranging_modes);
      if (name == "State") {
        return sd_bus_message_append(reply, "s", std::string(DeviceStateName(d.state)).c_str());
      }
      return sd_bus_error_setf(error, kErrorInvalidArgs, "no property %s", property);
    });
  }

  static int GetPosition(sd_bus_message* m, void* userdata, sd_bus_error* error) {
    return Guard(error, [&] {
      const LocatorService& s = Of(userdata);
      if (!s.fix_) return sd_bus_error_set(error, kErrorNoFix, "no position fix yet");
      sd_bus_message* reply = nullptr;
      int r = sd_bus_message_new_method_return(m, &reply);
      if (r < 0) return r;
      SdBusMessagePtr owned(reply);
      if ((r = AppendFixDict(reply, *s.fix_)) < 0) return r;
      return sd_bus_send(nullptr, reply, nullptr);
    });
  }

  static int GetPosterior(sd_bus_message* m, void* userdata, sd_bus_error* error) {
    return Guard(error, [&] {
      LocatorService& s = Of(userdata);
      uint32_t max_cells = 0;
      int r = sd_bus_message_read(m, "u", &max_cells);
      if (r < 0) return r;
      if (max_cells == 0) return sd_bus_error_set(error, kErrorInvalidArgs, "max_cells is 0");
      if (!s.handlers_.get_posterior) {
        return sd_bus_error_set(error, kErrorNotSupported, "no posterior here");
      }
      Result<PosteriorGrid> grid = s.handlers_.get_posterior(max_cells);
      if (!grid) return SetBusError(error, grid.error());
      sd_bus_message* reply = nullptr;
      if ((r = sd_bus_message_new_method_return(m, &reply)) < 0) return r;
      SdBusMessagePtr owned(reply);
      if ((r = sd_bus_message_open_container(reply, 'a', "{sv}")) < 0) return r;
      if ((r = sd_bus_message_append(reply, "{sv}", "Level", "i",
                                     static_cast<int32_t>(grid->level))) < 0) {
        return r;
      }
      if ((r = AppendDouble(reply, "OriginX", grid->origin_x_m)) < 0) return r;
      if ((r = AppendDouble(reply, "OriginY", grid->origin_y_m)) < 0) return r;
      if ((r = AppendDouble(reply, "CellMeters", grid->cell_m)) < 0) return r;
      if ((r = sd_bus_message_append(reply, "{sv}", "Width", "u", grid->width)) < 0) return r;
      if ((r = sd_bus_message_append(reply, "{sv}", "Height", "u", grid->height)) < 0) return r;
      if ((r = sd_bus_message_append(reply, "{sv}", "TimestampUSec", "t", grid->timestamp_usec)) <
          0) {
        return r;
      }
      if ((r = sd_bus_message_open_container(reply, 'e', "sv")) < 0) return r;
      if ((r = sd_bus_message_append(reply, "s", "Values")) < 0) return r;
      if ((r = sd_bus_message_open_container(reply, 'v', "ad")) < 0) return r;
      if ((r = sd_bus_message_append_array(reply, 'd', grid->values.data(),
                                           grid->values.size() * sizeof(double))) < 0) {
        return r;
      }
      if ((r = sd_bus_message_close_container(reply)) < 0) return r;
      if ((r = sd_bus_message_close_container(reply)) < 0) return r;
      if ((r = sd_bus_message_close_container(reply)) < 0) return r;
      return sd_bus_send(nullptr, reply, nullptr);
    });
  }

  static int GetSite(sd_bus_message* m, void* userdata, sd_bus_error* error) {
    return Guard(error, [&] {
      LocatorService& s = Of(userdata);
      if (!s.handlers_.get_site) return sd_bus_error_set(error, kErrorNotSupported, "no site");
      Result<std::string> site = s.handlers_.get_site();
      if (!site) return SetBusError(error, site.error());
      return sd_bus_reply_method_return(m, "s", site->c_str());
    });
  }

  static int GetOffsets(sd_bus_message* m, void* userdata, sd_bus_error* error) {
    return Guard(error, [&] {
      LocatorService& s = Of(userdata);
      if (!s.handlers_.get_offsets)
        return sd_bus_error_set(error, kErrorNotSupported, "no offsets");
      Result<std::vector<OffsetInfo>> offsets = s.handlers_.get_offsets();
      if (!offsets) return SetBusError(error, offsets.error());
      return ReplyWithArray(
          m, "(sssddtusb)", *offsets, [](sd_bus_message* reply, const OffsetInfo& o) {
            return sd_bus_message_append(reply, "(sssddtusb)", o.oui.c_str(), o.band.c_str(),
                                         o.mode.c_str(), o.offset_m, o.sd_m, o.n, o.places,
                                         o.source.c_str(), static_cast<int>(o.mismatch));
          });
    });
  }

  static int GetRssiLevels(sd_bus_message* m, void* userdata, sd_bus_error* error) {
    return Guard(error, [&] {
      LocatorService& s = Of(userdata);
      if (!s.handlers_.get_rssi_levels)
        return sd_bus_error_set(error, kErrorNotSupported, "no RSSI model");
      Result<std::vector<RssiLevelInfo>> levels = s.handlers_.get_rssi_levels();
      if (!levels) return SetBusError(error, levels.error());
      return ReplyWithArray(
          m, "(ssddt)", *levels, [](sd_bus_message* reply, const RssiLevelInfo& level) {
            return sd_bus_message_append(reply, "(ssddt)", level.ap.c_str(), level.band.c_str(),
                                         level.p0_dbm, level.sd_db, level.n);
          });
    });
  }

  // Methods that change state are for root and the daemon's own user: 0 if the caller is one,
  // else the error set on `error`.
  static int CheckMayChangeState(sd_bus_message* m, const LocatorService& s, const char* method,
                                 sd_bus_error* error) {
    sd_bus_creds* creds = nullptr;
    int r = sd_bus_query_sender_creds(m, SD_BUS_CREDS_EUID | SD_BUS_CREDS_AUGMENT, &creds);
    if (r < 0) return sd_bus_error_set(error, kErrorAccessDenied, "cannot identify the caller");
    SdBusCredsPtr owned(creds);
    uid_t euid = 0;
    if (sd_bus_creds_get_euid(creds, &euid) < 0) {
      return sd_bus_error_set(error, kErrorAccessDenied, "cannot identify the caller");
    }
    if (euid != 0 && euid != s.own_uid_) {
      return sd_bus_error_setf(error, kErrorAccessDenied,
                               "%s is for root (or rttlocd's own user), not uid %u", method,
                               static_cast<unsigned>(euid));
    }
    return 0;
  }

  static int Reload(sd_bus_message* m, void* userdata, sd_bus_error* error) {
    return Guard(error, [&] {
      LocatorService& s = Of(userdata);
      if (int r = CheckMayChangeState(m, s, "Reload", error); r < 0) return r;
      if (!s.handlers_.reload) return sd_bus_error_set(error, kErrorNotSupported, "no reload");
      Result<void> reloaded = s.handlers_.reload();
      if (!reloaded) return SetBusError(error, reloaded.error());
      return sd_bus_reply_method_return(m, "");
    });
  }

  static int ForgetOffsets(sd_bus_message* m, void* userdata, sd_bus_error* error) {
    return Guard(error, [&] {
      LocatorService& s = Of(userdata);
      if (int r = CheckMayChangeState(m, s, "ForgetOffsets", error); r < 0) return r;
      if (!s.handlers_.forget_offsets) {
        return sd_bus_error_set(error, kErrorNotSupported, "no learned offsets here");
      }
      Result<uint32_t> forgotten = s.handlers_.forget_offsets();
      if (!forgotten) return SetBusError(error, forgotten.error());
      return sd_bus_reply_method_return(m, "u", *forgotten);
    });
  }

  static int FindAccessPoint(sd_bus*, const char* path, const char*, void* userdata, void** found,
                             sd_bus_error*) {
    LocatorService& s = Of(userdata);
    auto it = s.aps_.find(ChildName(path, kAccessPointPrefix));
    if (it == s.aps_.end()) return 0;
    *found = &it->second;
    return 1;
  }

  static int FindDevice(sd_bus*, const char* path, const char*, void* userdata, void** found,
                        sd_bus_error*) {
    LocatorService& s = Of(userdata);
    const std::string name = ChildName(path, kDevicePrefix);
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos ||
        name.size() > 9) {
      return 0;
    }
    auto it = s.devices_.find(std::atoi(name.c_str()));
    if (it == s.devices_.end()) return 0;
    *found = &it->second;
    return 1;
  }

  static int EnumerateAccessPoints(sd_bus*, const char*, void* userdata, char*** nodes,
                                   sd_bus_error*) {
    std::vector<std::string> paths;
    for (const auto& [hex12, ap] : Of(userdata).aps_) paths.push_back(AccessPointPath(hex12));
    *nodes = MakeStrv(paths);
    return *nodes ? 0 : -ENOMEM;
  }

  static int EnumerateDevices(sd_bus*, const char*, void* userdata, char*** nodes, sd_bus_error*) {
    std::vector<std::string> paths;
    for (const auto& [ifindex, device] : Of(userdata).devices_)
      paths.push_back(DevicePath(ifindex));
    *nodes = MakeStrv(paths);
    return *nodes ? 0 : -ENOMEM;
  }
};

namespace {

using A = LocatorService::Access;

constexpr uint64_t kConst = SD_BUS_VTABLE_PROPERTY_CONST;
constexpr uint64_t kEmits = SD_BUS_VTABLE_PROPERTY_EMITS_CHANGE;

const sd_bus_vtable kManagerVtable[] = {
    SD_BUS_VTABLE_START(0),
    SD_BUS_PROPERTY("Version", "s", A::ManagerProperty, 0, kConst),
    SD_BUS_PROPERTY("State", "s", A::ManagerProperty, 0, kEmits),
    SD_BUS_PROPERTY("StateReason", "s", A::ManagerProperty, 0, kEmits),
    SD_BUS_PROPERTY("Backend", "s", A::ManagerProperty, 0, kEmits),
    SD_BUS_PROPERTY("SiteName", "s", A::ManagerProperty, 0, kEmits),
    SD_BUS_PROPERTY("Georeferenced", "b", A::ManagerProperty, 0, kEmits),
    SD_BUS_PROPERTY("DeviceIdentity", "s", A::ManagerProperty, 0, kEmits),
    SD_BUS_PROPERTY("ScanLevelsOnly", "b", A::ManagerProperty, 0, kEmits),
    SD_BUS_PROPERTY("NmeaSocket", "s", A::ManagerProperty, 0, kEmits),
    SD_BUS_PROPERTY("NmeaClients", "u", A::ManagerProperty, 0, kEmits),
    SD_BUS_METHOD_WITH_NAMES("GetPosition", "", , "a{sv}", SD_BUS_PARAM(fix), A::GetPosition,
                             SD_BUS_VTABLE_UNPRIVILEGED),
    SD_BUS_METHOD_WITH_NAMES("GetPosterior", "u", SD_BUS_PARAM(max_cells), "a{sv}",
                             SD_BUS_PARAM(grid), A::GetPosterior, SD_BUS_VTABLE_UNPRIVILEGED),
    SD_BUS_METHOD_WITH_NAMES("GetSite", "", , "s", SD_BUS_PARAM(site_json), A::GetSite,
                             SD_BUS_VTABLE_UNPRIVILEGED),
    SD_BUS_METHOD_WITH_NAMES("GetOffsets", "", , "a(sssddtusb)", SD_BUS_PARAM(offsets),
                             A::GetOffsets, SD_BUS_VTABLE_UNPRIVILEGED),
    SD_BUS_METHOD_WITH_NAMES("GetRssiLevels", "", , "a(ssddt)", SD_BUS_PARAM(levels),
                             A::GetRssiLevels, SD_BUS_VTABLE_UNPRIVILEGED),
    // Unprivileged for sd-bus: the handler checks the caller itself.
    SD_BUS_METHOD("Reload", "", "", A::Reload, SD_BUS_VTABLE_UNPRIVILEGED),
    SD_BUS_METHOD_WITH_NAMES("ForgetOffsets", "", , "u", SD_BUS_PARAM(forgotten), A::ForgetOffsets,
                             SD_BUS_VTABLE_UNPRIVILEGED),
    SD_BUS_VTABLE_END,
};

const sd_bus_vtable kPositionVtable[] = {
    SD_BUS_VTABLE_START(0),
    SD_BUS_PROPERTY("Fix", "(tdddiddddu)", A::PositionProperty, 0, kEmits),
    SD_BUS_PROPERTY("X", "d", A::PositionProperty, 0, kEmits),
    SD_BUS_PROPERTY("Y", "d", A::PositionProperty, 0, kEmits),
    SD_BUS_PROPERTY("Z", "d", A::PositionProperty, 0, kEmits),
    SD_BUS_PROPERTY("Level", "i", A::PositionProperty, 0, kEmits),
    SD_BUS_PROPERTY("Accuracy", "d", A::PositionProperty, 0, kEmits),
    SD_BUS_PROPERTY("Latitude", "d", A::PositionProperty, 0, kEmits),
    SD_BUS_PROPERTY("Longitude", "d", A::PositionProperty, 0, kEmits),
    SD_BUS_PROPERTY("Altitude", "d", A::PositionProperty, 0, kEmits),
    SD_BUS_PROPERTY("TimestampUSec", "t", A::PositionProperty, 0, kEmits),
    SD_BUS_SIGNAL_WITH_NAMES("Updated", "a{sv}", SD_BUS_PARAM(fix), 0),
    SD_BUS_VTABLE_END,
};

const sd_bus_vtable kDeviceVtable[] = {
    SD_BUS_VTABLE_START(0),
    SD_BUS_PROPERTY("Name", "s", A::DeviceProperty, 0, kEmits),
    SD_BUS_PROPERTY("Address", "s", A::DeviceProperty, 0, kEmits),
    SD_BUS_PROPERTY("Wiphy", "u", A::DeviceProperty, 0, kEmits),
    SD_BUS_PROPERTY("FtmInitiator", "b", A::DeviceProperty, 0, kEmits),
    SD_BUS_PROPERTY("MaxPeers", "u", A::DeviceProperty, 0, kEmits),
    SD_BUS_PROPERTY("Bandwidths", "as", A::DeviceProperty, 0, kEmits),
    SD_BUS_PROPERTY("RangingModes", "as", A::DeviceProperty, 0, kEmits),
    SD_BUS_PROPERTY("State", "s", A::DeviceProperty, 0, kEmits),
    SD_BUS_VTABLE_END,
};

const sd_bus_vtable kAccessPointVtable[] = {
    SD_BUS_VTABLE_START(0),
    SD_BUS_PROPERTY("Address", "s", A::AccessPointProperty, 0, kConst),
    SD_BUS_PROPERTY("Id", "s", A::AccessPointProperty, 0, kConst),
    SD_BUS_PROPERTY("FrequencyMHz", "u", A::AccessPointProperty, 0, kEmits),
    SD_BUS_PROPERTY("Position", "(ddd)", A::AccessPointProperty, 0, kEmits),
    SD_BUS_PROPERTY("Level", "i", A::AccessPointProperty, 0, kEmits),
    SD_BUS_PROPERTY("Band", "s", A::AccessPointProperty, 0, kEmits),
    SD_BUS_PROPERTY("OffsetMeters", "d", A::AccessPointProperty, 0, kEmits),
    SD_BUS_PROPERTY("OffsetSource", "s", A::AccessPointProperty, 0, kEmits),
    SD_BUS_PROPERTY("LastSeenUSec", "t", A::AccessPointProperty, 0, kEmits),
    SD_BUS_PROPERTY("LastRangeMeters", "d", A::AccessPointProperty, 0, kEmits),
    SD_BUS_PROPERTY("State", "s", A::AccessPointProperty, 0, kEmits),
    SD_BUS_VTABLE_END,
};

// Emission failures (a closed bus at shutdown) are not worth more than a debug line.
void Check(int r, const char* what) {
  if (r < 0) Log(LogLevel::kDebug, "%s: %s, ignoring", what, std::strerror(-r));
}

void EmitChanged(sd_bus* bus, const std::string& path, const char* interface,
                 const std::set<std::string>& names) {
  if (names.empty()) return;
  std::vector<char*> strv;
  for (const std::string& name : names) strv.push_back(const_cast<char*>(name.c_str()));
  strv.push_back(nullptr);
  Check(sd_bus_emit_properties_changed_strv(bus, path.c_str(), interface, strv.data()),
        "PropertiesChanged");
}

// Makes `objects` hold `next`, telling the object manager's clients: InterfacesRemoved for an
// object that went, while it can still be found; InterfacesAdded for a new one, once it can; and
// for one that stayed, the properties `diff(old, new, names)` finds changed wait in `changed` for
// the next flush. Returns whether any did.
template <typename Key, typename Info, typename PathOf, typename Diff>
bool Reconcile(sd_bus* bus, std::map<Key, Info>& objects, std::map<Key, Info> next,
               std::map<Key, std::set<std::string>>& changed, PathOf path_of, Diff diff) {
  for (auto it = objects.begin(); it != objects.end();) {
    if (next.count(it->first) == 0) {
      Check(sd_bus_emit_object_removed(bus, path_of(it->first).c_str()), "InterfacesRemoved");
      changed.erase(it->first);
      it = objects.erase(it);
    } else {
      ++it;
    }
  }
  bool any_changed = false;
  for (auto& [key, info] : next) {
    auto it = objects.find(key);
    if (it == objects.end()) {
      objects.emplace(key, std::move(info));
      Check(sd_bus_emit_object_added(bus, path_of(key).c_str()), "InterfacesAdded");
      continue;
    }
    std::set<std::string>& names = changed[key];
    diff(it->second, info, names);
    it->second = std::move(info);
    if (names.empty()) {
      changed.erase(key);
    } else {
      any_changed = true;
    }
  }
  return any_changed;
}

}  // namespace

LocatorService::LocatorService(sd_bus* bus, std::string version, Handlers handlers)
    : bus_(bus),
      version_(std::move(version)),
      handlers_(std::move(handlers)),
      own_uid_(geteuid()) {}

LocatorService::~LocatorService() {
  slots_.clear();  // unregisters the objects before the records they point to go
}

Result<std::unique_ptr<LocatorService>> LocatorService::Create(sd_bus* bus, EventLoop& loop,
                                                               std::string version,
                                                               Handlers handlers) {
  std::unique_ptr<LocatorService> service(
      new LocatorService(bus, std::move(version), std::move(handlers)));
  LocatorService* s = service.get();
  auto add = [&](int r, sd_bus_slot* slot, const char* what) -> Result<void> {
    if (r < 0) return SdError(r, what);
    s->slots_.emplace_back(slot);
    return core::Ok();
  };
  sd_bus_slot* slot = nullptr;
  RTTLOC_RETURN_IF_ERROR(
      add(sd_bus_add_object_manager(bus, &slot, kRootPath), slot, "sd_bus_add_object_manager"));
  RTTLOC_RETURN_IF_ERROR(
      add(sd_bus_add_object_vtable(bus, &slot, kRootPath, kManagerInterface, kManagerVtable, s),
          slot, "Manager vtable"));
  RTTLOC_RETURN_IF_ERROR(add(
      sd_bus_add_object_vtable(bus, &slot, kPositionPath, kPositionInterface, kPositionVtable, s),
      slot, "Position vtable"));
  RTTLOC_RETURN_IF_ERROR(
      add(sd_bus_add_fallback_vtable(bus, &slot, kAccessPointPrefix, kAccessPointInterface,
                                     kAccessPointVtable, A::FindAccessPoint, s),
          slot, "AccessPoint vtable"));
  RTTLOC_RETURN_IF_ERROR(
      add(sd_bus_add_node_enumerator(bus, &slot, kAccessPointPrefix, A::EnumerateAccessPoints, s),
          slot, "AccessPoint enumerator"));
  RTTLOC_RETURN_IF_ERROR(add(sd_bus_add_fallback_vtable(bus, &slot, kDevicePrefix, kDeviceInterface,
                                                        kDeviceVtable, A::FindDevice, s),
                             slot, "Device vtable"));
  RTTLOC_RETURN_IF_ERROR(
      add(sd_bus_add_node_enumerator(bus, &slot, kDevicePrefix, A::EnumerateDevices, s), slot,
          "Device enumerator"));
  RTTLOC_ASSIGN_OR_RETURN(s->flush_, loop.AddDeferred([s] { s->Flush(); }));
  const int r = sd_bus_attach_event(bus, loop.get(), SD_EVENT_PRIORITY_NORMAL);
  if (r < 0) return SdError(r, "sd_bus_attach_event");
  return service;
}

Result<void> LocatorService::RequestName() {
  const int r = sd_bus_request_name(bus_, kBusName, 0);
  if (r == -EEXIST || r == -EALREADY) {
    return MakeError(ErrorCode::kBusy, std::string(kBusName) + " is already owned on this bus");
  }
  if (r == -EACCES || r == -EPERM) {
    return MakeError(ErrorCode::kKernel,
                     std::string("the bus policy does not let this user own ") + kBusName, -r);
  }
  if (r < 0) return SdError(r, std::string("cannot own ") + kBusName);
  return core::Ok();
}

void LocatorService::MarkDirty() { flush_.Schedule(); }

void LocatorService::SetManager(const ManagerInfo& info) {
  AddIfChanged(manager_changed_, "State", manager_.state, info.state);
  AddIfChanged(manager_changed_, "StateReason", manager_.state_reason, info.state_reason);
  AddIfChanged(manager_changed_, "Backend", manager_.backend, info.backend);
  AddIfChanged(manager_changed_, "SiteName", manager_.site_name, info.site_name);
  AddIfChanged(manager_changed_, "Georeferenced", manager_.georeferenced, info.georeferenced);
  AddIfChanged(manager_changed_, "DeviceIdentity", manager_.device_identity, info.device_identity);
  AddIfChanged(manager_changed_, "ScanLevelsOnly", manager_.scan_levels_only,
               info.scan_levels_only);
  AddIfChanged(manager_changed_, "NmeaSocket", manager_.nmea_socket, info.nmea_socket);
  AddIfChanged(manager_changed_, "NmeaClients", manager_.nmea_clients, info.nmea_clients);
  manager_ = info;
  if (!manager_changed_.empty()) MarkDirty();
}

void LocatorService::PublishFix(const PositionFix& fix) {
  fix_ = fix;
  fix_changed_ = true;
  updates_.push_back(fix);
  MarkDirty();
}

void LocatorService::SetAccessPoints(std::vector<AccessPointInfo> aps) {
  std::map<std::string, AccessPointInfo> next;
  for (AccessPointInfo& ap : aps) {
    std::string key = ap.hex12;
    next.emplace(std::move(key), std::move(ap));
  }
  auto diff = [](const AccessPointInfo& old, const AccessPointInfo& ap,
                 std::set<std::string>& changed) {
    AddIfChanged(changed, "FrequencyMHz", old.frequency_mhz, ap.frequency_mhz);
    AddIfChanged(changed, "Position", std::make_tuple(old.x_m, old.y_m, old.z_m),
                 std::make_tuple(ap.x_m, ap.y_m, ap.z_m));
    AddIfChanged(changed, "Level", old.level, ap.level);
    AddIfChanged(changed, "Band", old.band, ap.band);
    AddIfChanged(changed, "OffsetMeters", old.offset_m, ap.offset_m);
    AddIfChanged(changed, "OffsetSource", old.offset_source, ap.offset_source);
    AddIfChanged(changed, "LastSeenUSec", old.last_seen_usec, ap.last_seen_usec);
    AddIfChanged(changed, "LastRangeMeters", old.last_range_m, ap.last_range_m);
    AddIfChanged(changed, "State", old.state, ap.state);
  };
  if (Reconcile(bus_, aps_, std::move(next), ap_changed_, AccessPointPath, diff)) MarkDirty();
}

void LocatorService::SetDevices(std::vector<core::DeviceInfo> devices) {
  std::map<int, core::DeviceInfo> next;
  for (core::DeviceInfo& device : devices) next[device.ifindex] = std::move(device);
  auto diff = [](const core::DeviceInfo& old, const core::DeviceInfo& device,
                 std::set<std::string>& changed) {
    AddIfChanged(changed, "Name", old.name, device.name);
    AddIfChanged(changed, "Address", old.address, device.address);
    AddIfChanged(changed, "Wiphy", old.wiphy, device.wiphy);
    AddIfChanged(changed, "FtmInitiator", old.ftm_initiator, device.ftm_initiator);
    AddIfChanged(changed, "MaxPeers", old.max_peers, device.max_peers);
    AddIfChanged(changed, "Bandwidths", old.bandwidths, device.bandwidths);
    AddIfChanged(changed, "RangingModes", old.ranging_modes, device.ranging_modes);
    AddIfChanged(changed, "State", old.state, device.state);
  };
  if (Reconcile(bus_, devices_, std::move(next), device_changed_, DevicePath, diff)) MarkDirty();
}

void LocatorService::Flush() {
  // The fix first: it is what clients wait for, and AP refreshes can be a hundred signals.
  if (fix_changed_) {
    // Every flat copy with the struct, in one signal: a client never sees half a fix.
    EmitChanged(bus_, kPositionPath, kPositionInterface,
                {"Fix", "X", "Y", "Z", "Level", "Accuracy", "Latitude", "Longitude", "Altitude",
                 "TimestampUSec"});
    fix_changed_ = false;
  }
  for (const PositionFix& fix : updates_) {
    sd_bus_message* signal = nullptr;
    int r = sd_bus_message_new_signal(bus_, &signal, kPositionPath, kPositionInterface, "Updated");
    if (r < 0) {
      Check(r, "Updated");
      break;
    }
    SdBusMessagePtr owned(signal);
    r = AppendFixDict(signal, fix);
    if (r >= 0) r = sd_bus_send(bus_, signal, nullptr);
    Check(r, "Updated");
  }
  updates_.clear();
  EmitChanged(bus_, kRootPath, kManagerInterface, manager_changed_);
  manager_changed_.clear();
  for (const auto& [ifindex, names] : device_changed_) {
    EmitChanged(bus_, DevicePath(ifindex), kDeviceInterface, names);
  }
  device_changed_.clear();
  for (const auto& [hex12, names] : ap_changed_) {
    EmitChanged(bus_, AccessPointPath(hex12), kAccessPointInterface, names);
  }
  ap_changed_.clear();
}

}  // namespace rttloc::sd
