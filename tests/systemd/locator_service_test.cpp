#include "systemd/locator_service.h"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <map>
#include <optional>
#include <regex>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/file_io.h"
#include "systemd/bus.h"

namespace rttloc::sd {
namespace {

// The service on one end of a socket pair and a client on the other, both on one loop: the D-Bus
// objects as any peer sees them, without a bus daemon.
class LocatorServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto loop = EventLoop::Create();
    ASSERT_TRUE(loop.has_value());
    loop_ = std::move(*loop);
    int fds[2];
    ASSERT_EQ(socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0, fds), 0);
    sd_bus* server = nullptr;
    ASSERT_GE(sd_bus_new(&server), 0);
    server_.reset(server);
    ASSERT_GE(sd_bus_set_fd(server, fds[0], fds[0]), 0);
    sd_id128_t id;
    ASSERT_GE(sd_id128_randomize(&id), 0);
    ASSERT_GE(sd_bus_set_server(server, 1, id), 0);
    ASSERT_GE(sd_bus_start(server), 0);
    sd_bus* client = nullptr;
    ASSERT_GE(sd_bus_new(&client), 0);
    client_.reset(client);
    ASSERT_GE(sd_bus_set_fd(client, fds[1], fds[1]), 0);
    ASSERT_GE(sd_bus_start(client), 0);
    ASSERT_GE(sd_bus_attach_event(client, loop_->get(), 0), 0);

    LocatorService::Handlers handlers;
    handlers.get_posterior = [this](uint32_t max_cells) -> core::Result<PosteriorGrid> {
      asked_cells_ = max_cells;
      if (max_cells == 13) return core::MakeError(core::ErrorCode::kUnsupported, "no grid");
      PosteriorGrid grid;
      grid.level = 2;
      grid.origin_x_m = -1.5;
      grid.cell_m = 2.0;
      grid.width = 2;
      grid.height = 1;
      grid.values = {0.25, 0.75};
      return grid;
    };
    handlers.get_site = []() -> core::Result<std::string> {
      throw std::runtime_error("site handler exploded");
    };
    handlers.get_offsets = [this]() -> core::Result<std::vector<OffsetInfo>> {
      if (no_offsets_) return core::MakeError(core::ErrorCode::kUnsupported, "no radio here");
      return std::vector<OffsetInfo>{
          {"a0:b1:c2", "5g-low", "one_sided", 2614.875, 0.5, 1260, 31, "learned", false},
          {"d0:e1:f2", "2g4", "one_sided", 452.25, 2.5, 180, 3, "restored", true}};
    };
    handlers.get_rssi_levels = [this]() -> core::Result<std::vector<RssiLevelInfo>> {
      if (no_offsets_) return core::MakeError(core::ErrorCode::kUnsupported, "no radio here");
      return std::vector<RssiLevelInfo>{{"*", "5GHz", -38.25, 4.0, 5210},
                                        {"ap07", "2.4GHz", -31.5, 2.75, 340}};
    };
    handlers.reload = [this]() -> core::Result<void> {
      ++reloads_;
      if (fail_reload_) return core::MakeError(core::ErrorCode::kParse, "x.conf:3: bad");
      return core::Ok();
    };
    handlers.forget_offsets = [this]() -> core::Result<uint32_t> {
      if (no_offsets_) return core::MakeError(core::ErrorCode::kUnsupported, "no radio here");
      return 7u;
    };
    auto service = LocatorService::Create(server, *loop_, "9.8.7", std::move(handlers));
    ASSERT_TRUE(service.has_value()) << service.error().ToString();
    service_ = std::move(*service);
    Pump();
  }

  void TearDown() override {
    slots_.clear();
    service_.reset();
    client_.reset();
    server_.reset();
  }

  void Pump() {
    for (int i = 0; i < 20; ++i) ASSERT_TRUE(loop_->RunOnce(i < 2 ? 10000 : 0).has_value());
  }

  struct CallResult {
    bool done = false;
    SdBusMessagePtr reply;
    std::string error_name;
    std::string error_message;
  };

  static int OnReply(sd_bus_message* m, void* userdata, sd_bus_error*) {
    auto* result = static_cast<CallResult*>(userdata);
    result->done = true;
    if (sd_bus_message_is_method_error(m, nullptr)) {
      const sd_bus_error* e = sd_bus_message_get_error(m);
      result->error_name = e->name;
      result->error_message = e->message ? e->message : "";
    } else {
      result->reply.reset(sd_bus_message_ref(m));
    }
    return 0;
  }

  // Sends `m` and runs the loop until the answer is in.
  CallResult Send(sd_bus_message* m) {
    CallResult result;
    sd_bus_slot* slot = nullptr;
    EXPECT_GE(sd_bus_call_async(client_.get(), &slot, m, OnReply, &result, 5'000'000), 0);
    SdBusSlotPtr owned(slot);
    for (int i = 0; i < 500 && !result.done; ++i) EXPECT_TRUE(loop_->RunOnce(10000).has_value());
    EXPECT_TRUE(result.done);
    sd_bus_message_unref(m);
    return result;
  }

  sd_bus_message* NewCall(const std::string& path, const char* interface, const char* member) {
    sd_bus_message* m = nullptr;
    EXPECT_GE(
        sd_bus_message_new_method_call(client_.get(), &m, nullptr, path.c_str(), interface, member),
        0);
    return m;
  }

  CallResult Call(const std::string& path, const char* interface, const char* member) {
    return Send(NewCall(path, interface, member));
  }

  CallResult GetProperty(const std::string& path, const char* interface, const char* name) {
    sd_bus_message* m = NewCall(path, "org.freedesktop.DBus.Properties", "Get");
    EXPECT_GE(sd_bus_message_append(m, "ss", interface, name), 0);
    return Send(m);
  }

  double GetDouble(const std::string& path, const char* interface, const char* name) {
    CallResult r = GetProperty(path, interface, name);
    double value = 0;
    EXPECT_TRUE(r.reply) << name << ": " << r.error_name;
    if (r.reply) {
      EXPECT_GE(sd_bus_message_read(r.reply.get(), "v", "d", &value), 0);
    }
    return value;
  }

  std::string GetString(const std::string& path, const char* interface, const char* name) {
    CallResult r = GetProperty(path, interface, name);
    const char* value = "";
    EXPECT_TRUE(r.reply) << name << ": " << r.error_name;
    if (r.reply) {
      EXPECT_GE(sd_bus_message_read(r.reply.get(), "v", "s", &value), 0);
    }
    return value;
  }

  // An "as" property; nullopt when the call fails.
  std::optional<std::vector<std::string>> GetStrings(const std::string& path, const char* interface,
                                                     const char* name) {
    CallResult r = GetProperty(path, interface, name);
    if (!r.reply) return std::nullopt;
    if (sd_bus_message_enter_container(r.reply.get(), 'v', "as") < 0) return std::nullopt;
    char** strv = nullptr;
    if (sd_bus_message_read_strv(r.reply.get(), &strv) < 0) return std::nullopt;
    std::vector<std::string> out;
    for (char** s = strv; s && *s; ++s) {
      out.push_back(*s);
      free(*s);
    }
    free(strv);
    return out;
  }

  // Signals the client receives, in order: "member path [names...]".
  void Watch(const char* interface, const char* member) {
    sd_bus_slot* slot = nullptr;
    ASSERT_GE(sd_bus_match_signal(client_.get(), &slot, nullptr, nullptr, interface, member,
                                  OnSignal, &signals_),
              0);
    slots_.emplace_back(slot);
  }

  static int OnSignal(sd_bus_message* m, void* userdata, sd_bus_error*) {
    auto* log = static_cast<std::vector<std::string>*>(userdata);
    std::string line = std::string(sd_bus_message_get_member(m)) + " " + sd_bus_message_get_path(m);
    const std::string member = sd_bus_message_get_member(m);
    if (member == "PropertiesChanged") {
      const char* interface = nullptr;
      sd_bus_message_read(m, "s", &interface);
      line += std::string(" ") + interface;
      sd_bus_message_enter_container(m, 'a', "{sv}");
      while (sd_bus_message_enter_container(m, 'e', "sv") > 0) {
        const char* name = nullptr;
        sd_bus_message_read(m, "s", &name);
        line += std::string(" ") + name;
        sd_bus_message_skip(m, "v");
        sd_bus_message_exit_container(m);
      }
    } else if (member == "InterfacesAdded" || member == "InterfacesRemoved") {
      const char* object = nullptr;
      sd_bus_message_read(m, "o", &object);
      line += std::string(" ") + object;
    } else if (member == "Updated") {
      line += " " + std::to_string(DictKeys(m).size()) + " keys";
    }
    log->push_back(line);
    return 0;
  }

  // Reads an a{sv} of doubles, ints, unsigned and uint64 into doubles by key.
  static std::map<std::string, double> DictKeys(sd_bus_message* m) {
    std::map<std::string, double> out;
    if (sd_bus_message_enter_container(m, 'a', "{sv}") < 0) return out;
    while (sd_bus_message_enter_container(m, 'e', "sv") > 0) {
      const char* key = nullptr;
      sd_bus_message_read(m, "s", &key);
      char type = 0;
      const char* contents = nullptr;
      sd_bus_message_peek_type(m, &type, &contents);
      std::string sig = contents ? contents : "";
      double value = 0;
      if (sig == "d") {
        sd_bus_message_read(m, "v", "d", &value);
      } else if (sig == "i") {
        int32_t v = 0;
        sd_bus_message_read(m, "v", "i", &v);
        value = v;
      } else if (sig == "u") {
        uint32_t v = 0;
        sd_bus_message_read(m, "v", "u", &v);
        value = v;
      } else if (sig == "t") {
        uint64_t v = 0;
        sd_bus_message_read(m, "v", "t", &v);
        value = static_cast<double>(v);
      } else {
        sd_bus_message_skip(m, "v");
        value = -1;
      }
      out[key] = value;
      sd_bus_message_exit_container(m);
    }
    sd_bus_message_exit_container(m);
    return out;
  }

  static PositionFix SampleFix() {
    PositionFix fix;
    fix.timestamp_usec = 1'700'000'000'123'456ull;
    fix.x_m = 12.5;
    fix.y_m = -3.25;
    fix.z_m = 1.2;
    fix.level = 1;
    fix.accuracy_m = 2.1;
    fix.latitude_deg = 42.36;
    fix.longitude_deg = -71.09;
    fix.altitude_m = 11.2;
    fix.used_aps = 7;
    return fix;
  }

  static AccessPointInfo SampleAp(const std::string& hex12, const std::string& state) {
    AccessPointInfo ap;
    ap.hex12 = hex12;
    ap.address = "a0:b1:c2:00:00:" + hex12.substr(10);
    ap.id = "ap-" + hex12.substr(10);
    ap.frequency_mhz = 5180;
    ap.x_m = 20;
    ap.y_m = 30;
    ap.z_m = 6.5;
    ap.band = "5g-low";
    ap.offset_m = 2612.0;
    ap.offset_source = "site";
    ap.last_seen_usec = 5;
    ap.last_range_m = 14.5;
    ap.state = state;
    return ap;
  }

  std::unique_ptr<EventLoop> loop_;
  SdBusPtr server_;
  SdBusPtr client_;
  std::unique_ptr<LocatorService> service_;
  std::vector<SdBusSlotPtr> slots_;
  std::vector<std::string> signals_;
  uint32_t asked_cells_ = 0;
  int reloads_ = 0;
  bool fail_reload_ = false;
  bool no_offsets_ = false;
};

TEST_F(LocatorServiceTest, ManagerPropertiesAndOnlyTheChangedOnesAreSignalled) {
  Watch("org.freedesktop.DBus.Properties", "PropertiesChanged");
  EXPECT_EQ(GetString(kRootPath, kManagerInterface, "Version"), "9.8.7");
  EXPECT_EQ(GetString(kRootPath, kManagerInterface, "State"), "starting");
  ManagerInfo info;
  info.state = "ranging";
  info.backend = "sim";
  info.site_name = "Box store";
  service_->SetManager(info);
  info.state = "degraded";  // two changes in one iteration: one signal, final values
  info.state_reason = "no fix for 10 s";
  service_->SetManager(info);
  Pump();
  ASSERT_EQ(signals_.size(), 1u);
  EXPECT_EQ(signals_[0], std::string("PropertiesChanged ") + kRootPath + " " + kManagerInterface +
                             " Backend SiteName State StateReason");
  EXPECT_EQ(GetString(kRootPath, kManagerInterface, "State"), "degraded");
  EXPECT_EQ(GetString(kRootPath, kManagerInterface, "StateReason"), "no fix for 10 s");
  EXPECT_EQ(GetString(kRootPath, kManagerInterface, "DeviceIdentity"), "");
  service_->SetManager(info);  // no change: no signal
  Pump();
  EXPECT_EQ(signals_.size(), 1u);

  info.device_identity = "iwlwifi 72.daa05125.0 ty-a0-gf-a0-72.uc";  // the interface was chosen
  service_->SetManager(info);
  Pump();
  ASSERT_EQ(signals_.size(), 2u);
  EXPECT_EQ(signals_[1], std::string("PropertiesChanged ") + kRootPath + " " + kManagerInterface +
                             " DeviceIdentity");
  EXPECT_EQ(GetString(kRootPath, kManagerInterface, "DeviceIdentity"),
            "iwlwifi 72.daa05125.0 ty-a0-gf-a0-72.uc");

  auto scan_levels_only = [&] {
    CallResult r = GetProperty(kRootPath, kManagerInterface, "ScanLevelsOnly");
    int value = -1;
    EXPECT_TRUE(r.reply) << r.error_name;
    if (r.reply) {
      EXPECT_GE(sd_bus_message_read(r.reply.get(), "v", "b", &value), 0);
    }
    return value;
  };
  EXPECT_EQ(scan_levels_only(), 0);
  info.scan_levels_only = true;  // a NIC without an FTM initiator under Ftm=auto
  service_->SetManager(info);
  Pump();
  ASSERT_EQ(signals_.size(), 3u);
  EXPECT_EQ(signals_[2], std::string("PropertiesChanged ") + kRootPath + " " + kManagerInterface +
                             " ScanLevelsOnly");
  EXPECT_EQ(scan_levels_only(), 1);
}

TEST_F(LocatorServiceTest, GetPositionIsNoFixUntilTheFirstFix) {
  CallResult before = Call(kRootPath, kManagerInterface, "GetPosition");
  EXPECT_EQ(before.error_name, kErrorNoFix);
  EXPECT_EQ(GetDouble(kPositionPath, kPositionInterface, "X"), kUnknown);
  EXPECT_EQ(GetDouble(kPositionPath, kPositionInterface, "Altitude"), kUnknown);

  PositionFix fix = SampleFix();
  fix.source_time_s = 31.5;
  fix.truth = TruthInfo{12.0, -3.0, 1, 0.56};
  service_->PublishFix(fix);
  CallResult after = Call(kRootPath, kManagerInterface, "GetPosition");
  ASSERT_TRUE(after.reply) << after.error_name;
  const std::map<std::string, double> keys = DictKeys(after.reply.get());
  const std::map<std::string, double> want = {
      {"X", 12.5},
      {"Y", -3.25},
      {"Z", 1.2},
      {"Level", 1},
      {"Accuracy", 2.1},
      {"Latitude", 42.36},
      {"Longitude", -71.09},
      {"Altitude", 11.2},
      {"UsedAps", 7},
      {"SourceTimeSec", 31.5},
      {"TruthX", 12.0},
      {"TruthY", -3.0},
      {"TruthLevel", 1},
      {"ErrorMeters", 0.56},
      {"TimestampUSec", static_cast<double>(1'700'000'000'123'456ull)}};
  EXPECT_EQ(keys, want);
}

TEST_F(LocatorServiceTest, AFixIsOnePropertiesChangedWithEveryFlatCopyThenOneUpdated) {
  Watch("org.freedesktop.DBus.Properties", "PropertiesChanged");
  Watch(kPositionInterface, "Updated");
  service_->PublishFix(SampleFix());
  Pump();
  ASSERT_EQ(signals_.size(), 2u);
  EXPECT_EQ(signals_[0], std::string("PropertiesChanged ") + kPositionPath + " " +
                             kPositionInterface +
                             " Accuracy Altitude Fix Latitude Level Longitude TimestampUSec X Y Z");
  EXPECT_EQ(signals_[1], std::string("Updated ") + kPositionPath + " 10 keys");

  CallResult r = GetProperty(kPositionPath, kPositionInterface, "Fix");
  ASSERT_TRUE(r.reply);
  ASSERT_GE(sd_bus_message_enter_container(r.reply.get(), 'v', "(tdddiddddu)"), 0);
  uint64_t t = 0;
  double x, y, z, accuracy, lat, lon, alt;
  int32_t level = 0;
  uint32_t used = 0;
  ASSERT_GE(sd_bus_message_read(r.reply.get(), "(tdddiddddu)", &t, &x, &y, &z, &level, &accuracy,
                                &lat, &lon, &alt, &used),
            0);
  EXPECT_EQ(t, 1'700'000'000'123'456ull);
  EXPECT_EQ(x, 12.5);
  EXPECT_EQ(y, -3.25);
  EXPECT_EQ(level, 1);
  EXPECT_EQ(accuracy, 2.1);
  EXPECT_EQ(alt, 11.2);
  EXPECT_EQ(used, 7u);
}

TEST_F(LocatorServiceTest, TheFixGoesOutBeforeAccessPointAndManagerChanges) {
  service_->SetAccessPoints({SampleAp("a0b1c2000001", "candidate")});
  Pump();
  Watch("org.freedesktop.DBus.Properties", "PropertiesChanged");
  Watch(kPositionInterface, "Updated");
  service_->SetAccessPoints({SampleAp("a0b1c2000001", "responding")});
  ManagerInfo info;
  info.state = "ranging";
  service_->SetManager(info);
  service_->PublishFix(SampleFix());
  Pump();
  ASSERT_EQ(signals_.size(), 4u);
  EXPECT_EQ(signals_[0].rfind(std::string("PropertiesChanged ") + kPositionPath, 0), 0u);
  EXPECT_EQ(signals_[1].rfind("Updated", 0), 0u);
  EXPECT_EQ(signals_[2].rfind(std::string("PropertiesChanged ") + kRootPath + " ", 0), 0u);
  EXPECT_EQ(signals_[3], "PropertiesChanged " + AccessPointPath("a0b1c2000001") + " " +
                             kAccessPointInterface + " State");
}

TEST_F(LocatorServiceTest, AccessPointsComeChangeAndGo) {
  Watch("org.freedesktop.DBus.ObjectManager", nullptr);
  Watch("org.freedesktop.DBus.Properties", "PropertiesChanged");
  service_->SetAccessPoints(
      {SampleAp("a0b1c2000001", "candidate"), SampleAp("a0b1c2000002", "responding")});
  Pump();
  const std::string ap1 = AccessPointPath("a0b1c2000001");
  const std::string ap2 = AccessPointPath("a0b1c2000002");
  EXPECT_EQ(signals_,
            (std::vector<std::string>{std::string("InterfacesAdded ") + kRootPath + " " + ap1,
                                      std::string("InterfacesAdded ") + kRootPath + " " + ap2}));
  EXPECT_EQ(GetString(ap1, kAccessPointInterface, "Address"), "a0:b1:c2:00:00:01");
  EXPECT_EQ(GetString(ap1, kAccessPointInterface, "Band"), "5g-low");
  EXPECT_EQ(GetDouble(ap2, kAccessPointInterface, "OffsetMeters"), 2612.0);
  EXPECT_EQ(GetString(ap2, kAccessPointInterface, "OffsetSource"), "site");

  signals_.clear();
  AccessPointInfo changed = SampleAp("a0b1c2000001", "responding");
  changed.last_range_m = 15.0;
  service_->SetAccessPoints({changed});
  Pump();
  EXPECT_EQ(signals_,
            (std::vector<std::string>{std::string("InterfacesRemoved ") + kRootPath + " " + ap2,
                                      "PropertiesChanged " + ap1 + " " + kAccessPointInterface +
                                          " LastRangeMeters State"}));
  EXPECT_EQ(GetString(ap1, kAccessPointInterface, "State"), "responding");
  CallResult gone = GetProperty(ap2, kAccessPointInterface, "State");
  EXPECT_FALSE(gone.reply);
  EXPECT_EQ(service_->access_point_count(), 1u);

  // GetManagedObjects lists what is there now.
  CallResult managed = Call(kRootPath, "org.freedesktop.DBus.ObjectManager", "GetManagedObjects");
  ASSERT_TRUE(managed.reply);
  std::set<std::string> paths;
  sd_bus_message* m = managed.reply.get();
  ASSERT_GE(sd_bus_message_enter_container(m, 'a', "{oa{sa{sv}}}"), 0);
  while (sd_bus_message_enter_container(m, 'e', "oa{sa{sv}}") > 0) {
    const char* path = nullptr;
    sd_bus_message_read(m, "o", &path);
    paths.insert(path);
    sd_bus_message_skip(m, "a{sa{sv}}");
    sd_bus_message_exit_container(m);
  }
  EXPECT_EQ(paths, (std::set<std::string>{kPositionPath, ap1}));
}

TEST_F(LocatorServiceTest, DevicesAreObjectsByIfindex) {
  core::DeviceInfo device;
  device.ifindex = 3;
  device.name = "wlan0";
  device.wiphy = 1;
  device.ftm_initiator = true;
  device.max_peers = 8;
  device.bandwidths = {"20", "40", "80"};
  device.state = core::DeviceState::kRanging;
  service_->SetDevices({device});
  Pump();
  EXPECT_EQ(GetString(DevicePath(3), kDeviceInterface, "Name"), "wlan0");
  EXPECT_EQ(GetString(DevicePath(3), kDeviceInterface, "State"), "ranging");
  CallResult bandwidths = GetProperty(DevicePath(3), kDeviceInterface, "Bandwidths");
  ASSERT_TRUE(bandwidths.reply);
  char** strv = nullptr;
  ASSERT_GE(sd_bus_message_enter_container(bandwidths.reply.get(), 'v', "as"), 0);
  ASSERT_GE(sd_bus_message_read_strv(bandwidths.reply.get(), &strv), 0);
  std::vector<std::string> got;
  for (char** s = strv; s && *s; ++s) {
    got.push_back(*s);
    free(*s);
  }
  free(strv);
  EXPECT_EQ(got, (std::vector<std::string>{"20", "40", "80"}));
  EXPECT_FALSE(GetProperty(DevicePath(4), kDeviceInterface, "Name").reply);
}

TEST_F(LocatorServiceTest, DeviceRangingModesAreTheDevicesAndChangeWithIt) {
  core::DeviceInfo device;
  device.ifindex = 3;
  device.ftm_initiator = true;
  device.ranging_modes = {"two_sided"};
  service_->SetDevices({device});
  Pump();
  EXPECT_EQ(GetStrings(DevicePath(3), kDeviceInterface, "RangingModes"),
            (std::vector<std::string>{"two_sided"}));
  Watch("org.freedesktop.DBus.Properties", "PropertiesChanged");
  device.ranging_modes = {"two_sided", "one_sided"};  // a driver that offers one-sided RTT
  service_->SetDevices({device});
  Pump();
  EXPECT_EQ(signals_, (std::vector<std::string>{"PropertiesChanged " + DevicePath(3) + " " +
                                                kDeviceInterface + " RangingModes"}));
  EXPECT_EQ(GetStrings(DevicePath(3), kDeviceInterface, "RangingModes"),
            (std::vector<std::string>{"two_sided", "one_sided"}));
  device.ranging_modes.clear();  // no FTM initiator: an empty list, not a missing property
  device.ftm_initiator = false;
  service_->SetDevices({device});
  Pump();
  EXPECT_EQ(GetStrings(DevicePath(3), kDeviceInterface, "RangingModes"),
            std::vector<std::string>{});
}

TEST_F(LocatorServiceTest, GetPosteriorPassesTheCellLimitAndMapsErrors) {
  sd_bus_message* m = NewCall(kRootPath, kManagerInterface, "GetPosterior");
  ASSERT_GE(sd_bus_message_append(m, "u", 5000u), 0);
  CallResult r = Send(m);
  ASSERT_TRUE(r.reply) << r.error_name;
  EXPECT_EQ(asked_cells_, 5000u);
  std::vector<double> values;
  std::map<std::string, double> scalars;
  sd_bus_message* reply = r.reply.get();
  ASSERT_GE(sd_bus_message_enter_container(reply, 'a', "{sv}"), 0);
  while (sd_bus_message_enter_container(reply, 'e', "sv") > 0) {
    const char* key = nullptr;
    sd_bus_message_read(reply, "s", &key);
    if (std::string(key) == "Values") {
      ASSERT_GE(sd_bus_message_enter_container(reply, 'v', "ad"), 0);
      const void* data = nullptr;
      size_t size = 0;
      ASSERT_GE(sd_bus_message_read_array(reply, 'd', &data, &size), 0);
      const double* d = static_cast<const double*>(data);
      values.assign(d, d + size / sizeof(double));
      sd_bus_message_exit_container(reply);
    } else {
      char type = 0;
      const char* contents = nullptr;
      sd_bus_message_peek_type(reply, &type, &contents);
      double value = 0;
      if (std::string(contents) == "d") {
        sd_bus_message_read(reply, "v", "d", &value);
      } else if (std::string(contents) == "u") {
        uint32_t v;
        sd_bus_message_read(reply, "v", "u", &v);
        value = v;
      } else if (std::string(contents) == "i") {
        int32_t v;
        sd_bus_message_read(reply, "v", "i", &v);
        value = v;
      } else {
        sd_bus_message_skip(reply, "v");
      }
      scalars[key] = value;
    }
    sd_bus_message_exit_container(reply);
  }
  EXPECT_EQ(values, (std::vector<double>{0.25, 0.75}));
  EXPECT_EQ(scalars["Width"], 2);
  EXPECT_EQ(scalars["Height"], 1);
  EXPECT_EQ(scalars["Level"], 2);
  EXPECT_EQ(scalars["OriginX"], -1.5);
  EXPECT_EQ(scalars["CellMeters"], 2.0);

  m = NewCall(kRootPath, kManagerInterface, "GetPosterior");
  ASSERT_GE(sd_bus_message_append(m, "u", 0u), 0);
  EXPECT_EQ(Send(m).error_name, kErrorInvalidArgs);
  m = NewCall(kRootPath, kManagerInterface, "GetPosterior");
  ASSERT_GE(sd_bus_message_append(m, "u", 13u), 0);
  EXPECT_EQ(Send(m).error_name, kErrorNotSupported);
}

TEST_F(LocatorServiceTest, GetOffsetsListsEveryKeyOrSaysWhyNot) {
  CallResult r = Call(kRootPath, kManagerInterface, "GetOffsets");
  ASSERT_TRUE(r.reply) << r.error_name << ": " << r.error_message;
  sd_bus_message* m = r.reply.get();
  ASSERT_GE(sd_bus_message_enter_container(m, 'a', "(sssddtusb)"), 0);
  std::vector<std::string> rows;
  for (;;) {
    const char *oui, *band, *mode, *source;
    double offset_m, sd_m;
    uint64_t n;
    uint32_t places;
    int mismatch;
    const int read = sd_bus_message_read(m, "(sssddtusb)", &oui, &band, &mode, &offset_m, &sd_m, &n,
                                         &places, &source, &mismatch);
    ASSERT_GE(read, 0);
    if (read == 0) break;
    rows.push_back(std::string(oui) + " " + band + " " + mode + " " + std::to_string(offset_m) +
                   " " + std::to_string(sd_m) + " " + std::to_string(n) + " " +
                   std::to_string(places) + " " + source + " " + (mismatch ? "yes" : "no"));
  }
  EXPECT_EQ(rows, (std::vector<std::string>{
                      "a0:b1:c2 5g-low one_sided 2614.875000 0.500000 1260 31 learned no",
                      "d0:e1:f2 2g4 one_sided 452.250000 2.500000 180 3 restored yes"}));
  no_offsets_ = true;
  CallResult none = Call(kRootPath, kManagerInterface, "GetOffsets");
  EXPECT_EQ(none.error_name, kErrorNotSupported);
  EXPECT_EQ(none.error_message, "no radio here");
}

TEST_F(LocatorServiceTest, GetRssiLevelsListsTheLearnedLevelsOrSaysWhyNot) {
  CallResult r = Call(kRootPath, kManagerInterface, "GetRssiLevels");
  ASSERT_TRUE(r.reply) << r.error_name << ": " << r.error_message;
  sd_bus_message* m = r.reply.get();
  ASSERT_GE(sd_bus_message_enter_container(m, 'a', "(ssddt)"), 0);
  std::vector<std::string> rows;
  for (;;) {
    const char *ap, *band;
    double p0_dbm, sd_db;
    uint64_t n;
    const int read = sd_bus_message_read(m, "(ssddt)", &ap, &band, &p0_dbm, &sd_db, &n);
    ASSERT_GE(read, 0);
    if (read == 0) break;
    rows.push_back(std::string(ap) + " " + band + " " + std::to_string(p0_dbm) + " " +
                   std::to_string(sd_db) + " " + std::to_string(n));
  }
  EXPECT_EQ(rows, (std::vector<std::string>{"* 5GHz -38.250000 4.000000 5210",
                                            "ap07 2.4GHz -31.500000 2.750000 340"}));
  no_offsets_ = true;
  CallResult none = Call(kRootPath, kManagerInterface, "GetRssiLevels");
  EXPECT_EQ(none.error_name, kErrorNotSupported);
  EXPECT_EQ(none.error_message, "no radio here");
}

TEST_F(LocatorServiceTest, AThrowingHandlerAnswersFailedAndTheServiceGoesOn) {
  CallResult r = Call(kRootPath, kManagerInterface, "GetSite");
  EXPECT_EQ(r.error_name, kErrorFailed);
  EXPECT_EQ(r.error_message, "site handler exploded");
  EXPECT_EQ(GetString(kRootPath, kManagerInterface, "Version"), "9.8.7");
}

TEST_F(LocatorServiceTest, ReloadRunsForRootAndReportsABadConfiguration) {
  if (geteuid() != 0) GTEST_SKIP() << "needs to run as root (the caller check allows root)";
  CallResult ok = Call(kRootPath, kManagerInterface, "Reload");
  EXPECT_TRUE(ok.reply) << ok.error_name << ": " << ok.error_message;
  EXPECT_EQ(reloads_, 1);
  fail_reload_ = true;
  CallResult bad = Call(kRootPath, kManagerInterface, "Reload");
  EXPECT_EQ(bad.error_name, kErrorInvalidConfig);
  EXPECT_EQ(bad.error_message, "x.conf:3: bad");
}

TEST_F(LocatorServiceTest, ForgetOffsetsRunsForRootAndSaysHowManyItForgot) {
  if (geteuid() != 0) GTEST_SKIP() << "needs to run as root (the caller check allows root)";
  CallResult ok = Call(kRootPath, kManagerInterface, "ForgetOffsets");
  ASSERT_TRUE(ok.reply) << ok.error_name << ": " << ok.error_message;
  uint32_t forgotten = 0;
  ASSERT_GE(sd_bus_message_read(ok.reply.get(), "u", &forgotten), 0);
  EXPECT_EQ(forgotten, 7u);
  no_offsets_ = true;
  CallResult absent = Call(kRootPath, kManagerInterface, "ForgetOffsets");
  EXPECT_EQ(absent.error_name, kErrorNotSupported);
  EXPECT_EQ(absent.error_message, "no radio here");
}

// Canonical form of introspection XML for our interfaces: one line per member, argument and
// annotation, attributes sorted, so attribute order and whitespace do not matter.
std::string Canonical(const std::string& xml) {
  static const std::regex tag(
      R"(<(/?)(interface|method|signal|property|arg|annotation)\b([^>]*?)(/?)>)");
  static const std::regex attribute(R"re((\w+)="([^"]*)")re");
  std::string out;
  std::string interface;
  bool ours = false;
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), tag); it != std::sregex_iterator();
       ++it) {
    const std::smatch& match = *it;
    const std::string element = match[2];
    const std::string attributes = match[3];
    if (match[1] == "/") {
      if (element == "interface") ours = false;
      continue;
    }
    std::map<std::string, std::string> attrs;
    for (auto a = std::sregex_iterator(attributes.begin(), attributes.end(), attribute);
         a != std::sregex_iterator(); ++a) {
      attrs[(*a)[1]] = (*a)[2];
    }
    if (element == "interface") {
      ours = attrs["name"].rfind("org.rttloc.", 0) == 0;
      if (!ours) continue;
    }
    if (!ours) continue;
    out += element;
    for (const auto& [key, value] : attrs) {
      if (element == "arg" && key == "name") continue;  // names are documentation
      out += " " + key + "=" + value;
    }
    out += "\n";
  }
  return out;
}

std::string InterfaceBlock(const std::string& canonical, const std::string& name) {
  const std::string start = "interface name=" + name + "\n";
  const size_t begin = canonical.find(start);
  if (begin == std::string::npos) return {};
  const size_t end = canonical.find("interface name=", begin + start.size());
  return canonical.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
}

TEST_F(LocatorServiceTest, IntrospectionMatchesTheXmlInTheTree) {
  auto xml =
      core::ReadFileText(std::string(RTTLOC_SOURCE_DIR) + "/systemd/org.rttloc.Locator1.xml");
  ASSERT_TRUE(xml.has_value());
  const std::string want = Canonical(*xml);
  service_->SetAccessPoints({SampleAp("a0b1c2000001", "candidate")});
  core::DeviceInfo device;
  device.ifindex = 3;
  service_->SetDevices({device});
  Pump();
  const std::vector<std::pair<std::string, std::string>> objects = {
      {kRootPath, kManagerInterface},
      {kPositionPath, kPositionInterface},
      {DevicePath(3), kDeviceInterface},
      {AccessPointPath("a0b1c2000001"), kAccessPointInterface}};
  for (const auto& [path, interface] : objects) {
    CallResult r = Call(path, "org.freedesktop.DBus.Introspectable", "Introspect");
    ASSERT_TRUE(r.reply) << path;
    const char* text = nullptr;
    ASSERT_GE(sd_bus_message_read(r.reply.get(), "s", &text), 0);
    const std::string got = InterfaceBlock(Canonical(text), interface);
    EXPECT_FALSE(got.empty()) << path << " lacks " << interface;
    EXPECT_EQ(got, InterfaceBlock(want, interface)) << path;
  }
}

}  // namespace
}  // namespace rttloc::sd
