#include "core/offset_state.h"

#include <gtest/gtest.h>

#include <string>

namespace rttloc::core {
namespace {

LearnedOffset Offset(const char* oui, SubBand band, RangingMode mode, double offset_m, size_t n,
                     OffsetSource source, bool mismatch, double sd_m, size_t places = 0) {
  LearnedOffset offset;
  offset.key = {*ParseOui(oui), band, mode};
  offset.offset_m = offset_m;
  offset.n = n;
  offset.source = source;
  offset.mismatch = mismatch;
  offset.sd_m = sd_m;
  offset.places = places;
  return offset;
}

constexpr const char* kIntel = "iwlwifi 72.daa05125.0 ty-a0-gf-a0-72.uc";
constexpr const char* kQualcomm = "ath11k_pci WLAN.HSP.1.1-03125-QCAHSPSWPL_V1_V2_SILICONZ_LITE-3";

OffsetState GoodState() {
  OffsetState state;
  state.site_name = "Box store";
  state.written_usec = 1'765'000'000'123'456;
  DeviceOffsets intel;
  intel.device = kIntel;
  intel.written_usec = 1'765'000'000'123'456;
  intel.offsets = {
      Offset("a0:b1:c2", SubBand::k5gLow, RangingMode::kOneSided, 2612.123456789012, 345,
             OffsetSource::kLearned, false, 1.25, 17),
      Offset("a0:b1:c2", SubBand::k2g4, RangingMode::kOneSided, 451.5, 60,
             OffsetSource::kInitialised, true, 30.0),
      Offset("00:11:22", SubBand::k5gDfs, RangingMode::kTwoSided, -0.73, 12,
             OffsetSource::kRestored, false, 0.5),
  };
  intel.rssi_p0 = {{"*", BandFamily::k5g, -22.375, 4.0, 100},
                   {"ap-7", BandFamily::k2g4, -19.5, 0.75, 240}};
  state.devices.push_back(intel);
  DeviceOffsets qualcomm;
  qualcomm.device = kQualcomm;
  qualcomm.written_usec = 1'764'000'000'000'000;
  qualcomm.offsets = {Offset("a0:b1:c2", SubBand::k5gLow, RangingMode::kOneSided, 2491.5, 1200,
                             OffsetSource::kLearned, false, 0.75)};
  state.devices.push_back(qualcomm);
  return state;
}

void ExpectSameOffsets(const std::vector<LearnedOffset>& got,
                       const std::vector<LearnedOffset>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].key, want[i].key);
    EXPECT_EQ(got[i].offset_m, want[i].offset_m);  // bit for bit
    EXPECT_EQ(got[i].sd_m, want[i].sd_m);
    EXPECT_EQ(got[i].n, want[i].n);
    EXPECT_EQ(got[i].source, want[i].source);
    EXPECT_EQ(got[i].mismatch, want[i].mismatch);
    EXPECT_EQ(got[i].places, want[i].places);
  }
}

TEST(OffsetStateTest, RoundTripsExactly) {
  const OffsetState state = GoodState();
  const std::string text = OffsetStateToJson(state);
  auto parsed = ParseOffsetState(text, "offsets.json");
  ASSERT_TRUE(parsed.has_value()) << parsed.error().ToString();
  EXPECT_EQ(parsed->site_name, state.site_name);
  EXPECT_EQ(parsed->written_usec, state.written_usec);
  ASSERT_EQ(parsed->devices.size(), state.devices.size());
  for (size_t i = 0; i < state.devices.size(); ++i) {
    EXPECT_EQ(parsed->devices[i].device, state.devices[i].device);
    EXPECT_EQ(parsed->devices[i].written_usec, state.devices[i].written_usec);
    ExpectSameOffsets(parsed->devices[i].offsets, state.devices[i].offsets);
    const std::vector<StoredP0>& got = parsed->devices[i].rssi_p0;
    const std::vector<StoredP0>& want = state.devices[i].rssi_p0;
    ASSERT_EQ(got.size(), want.size());
    for (size_t k = 0; k < want.size(); ++k) {
      EXPECT_EQ(got[k].ap, want[k].ap);
      EXPECT_EQ(got[k].family, want[k].family);
      EXPECT_EQ(got[k].p0_dbm, want[k].p0_dbm);
      EXPECT_EQ(got[k].sd_db, want[k].sd_db);
      EXPECT_EQ(got[k].n, want[k].n);
    }
  }
  EXPECT_EQ(OffsetStateToJson(*parsed), text);
}

TEST(OffsetStateTest, WritesVersionFourWithFormatSiteTimeAndDevices) {
  const std::string text = OffsetStateToJson(GoodState());
  EXPECT_NE(text.find("\"format\": \"rttloc-offsets\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"version\": 4"), std::string::npos) << text;
  EXPECT_NE(text.find("\"places\": 17"), std::string::npos) << text;
  EXPECT_NE(text.find("\"site\": \"Box store\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"device\": \"iwlwifi 72.daa05125.0 ty-a0-gf-a0-72.uc\""), std::string::npos)
      << text;
  EXPECT_NE(text.find("\"written_usec\": 1765000000123456"), std::string::npos) << text;
  EXPECT_EQ(text.back(), '\n');
}

TEST(OffsetStateTest, EmptyListsAreValid) {
  OffsetState state;
  state.site_name = "Lab";
  auto parsed = ParseOffsetState(OffsetStateToJson(state), "s");
  ASSERT_TRUE(parsed.has_value()) << parsed.error().ToString();
  EXPECT_TRUE(parsed->devices.empty());
  state.devices.push_back({kIntel, 5, {}, {}});
  parsed = ParseOffsetState(OffsetStateToJson(state), "s");
  ASSERT_TRUE(parsed.has_value()) << parsed.error().ToString();
  ASSERT_EQ(parsed->devices.size(), 1u);
  EXPECT_TRUE(parsed->devices[0].offsets.empty());
}

// A device starts from its own offsets. A known device takes an unknown one's (a version-1 file);
// an unknown device (a replay) takes the most recently written.
TEST(OffsetStateTest, FindsADevicesOffsets) {
  OffsetState state = GoodState();
  EXPECT_EQ(FindDeviceOffsets(state, kIntel), &state.devices[0]);
  EXPECT_EQ(FindDeviceOffsets(state, kQualcomm), &state.devices[1]);
  EXPECT_EQ(FindDeviceOffsets(state, "mt7921e 20230526"), nullptr);
  EXPECT_EQ(FindDeviceOffsets(state, ""), &state.devices[0]);
  state.devices[1].written_usec = state.devices[0].written_usec + 1;
  EXPECT_EQ(FindDeviceOffsets(state, ""), &state.devices[1]);
  state.devices.push_back({"", 1, {}, {}});
  EXPECT_EQ(FindDeviceOffsets(state, "mt7921e 20230526"), &state.devices[2]);
  EXPECT_EQ(FindDeviceOffsets(state, ""), &state.devices[2]);
  EXPECT_EQ(FindDeviceOffsets(OffsetState{}, ""), nullptr);
}

TEST(OffsetStateTest, PutReplacesADevicesOffsetsAndKeepsTheOthers) {
  OffsetState state = GoodState();
  std::vector<LearnedOffset> learned = state.devices[1].offsets;
  learned[0].offset_m = 2493.25;
  learned.push_back(Offset("a0:b1:c2", SubBand::k6g, RangingMode::kOneSided, 2618.0, 0,
                           OffsetSource::kPrior, false, 30.0));  // not kept
  PutDeviceOffsets(state, kQualcomm, 1'766'000'000'000'000, learned);
  ASSERT_EQ(state.devices.size(), 2u);
  EXPECT_EQ(state.devices[0].device, kIntel);
  EXPECT_EQ(state.devices[0].offsets.size(), 3u);
  EXPECT_EQ(state.devices[1].written_usec, 1'766'000'000'000'000u);
  ASSERT_EQ(state.devices[1].offsets.size(), 1u);
  EXPECT_EQ(state.devices[1].offsets[0].offset_m, 2493.25);
  PutDeviceOffsets(state, "", 7, learned);
  ASSERT_EQ(state.devices.size(), 3u);
  EXPECT_EQ(state.devices[2].device, "");
}

// RSSI P0s are stored under the site's AP ids, so that an edited AP list does not give one AP's
// P0 to another; an AP the site no longer has is dropped.
TEST(OffsetStateTest, RssiP0sGoByTheSitesApIds) {
  Site site;
  site.aps.resize(3);
  site.aps[0].id = "entrance";
  site.aps[1].id = "ap-7";
  site.aps[2].id = "garden";
  const std::vector<LearnedP0> learned = {{-1, BandFamily::k5g, -22.375, 4.0, 100},
                                          {1, BandFamily::k2g4, -19.5, 0.75, 240}};
  const std::vector<StoredP0> stored = StoreP0s(site, learned);
  ASSERT_EQ(stored.size(), 2u);
  EXPECT_EQ(stored[0].ap, "*");
  EXPECT_EQ(stored[1].ap, "ap-7");
  EXPECT_EQ(stored[1].p0_dbm, -19.5);

  Site edited = site;
  edited.aps.erase(edited.aps.begin());  // ap-7 is now index 0
  std::vector<LearnedP0> restored = RestorableP0s(edited, stored);
  ASSERT_EQ(restored.size(), 2u);
  EXPECT_EQ(restored[0].ap_index, -1);
  EXPECT_EQ(restored[1].ap_index, 0);
  EXPECT_EQ(restored[1].family, BandFamily::k2g4);
  EXPECT_EQ(restored[1].n, 240u);
  edited.aps.erase(edited.aps.begin());
  restored = RestorableP0s(edited, stored);
  ASSERT_EQ(restored.size(), 1u);
  EXPECT_EQ(restored[0].ap_index, -1);
}

TEST(OffsetStateTest, PutForgetsTheLeastRecentlyWrittenDevicesBeyondTheLimit) {
  OffsetState state;
  for (size_t i = 0; i < kMaxStoredDevices + 3; ++i) {
    // Written out of order: device 2 is the oldest, then 0, 1, 3, 4, ...
    const uint64_t written = i == 2 ? 1 : 10 + i;
    PutDeviceOffsets(state, "card " + std::to_string(i), written, {});
  }
  ASSERT_EQ(state.devices.size(), kMaxStoredDevices);
  for (const DeviceOffsets& device : state.devices) {
    EXPECT_NE(device.device, "card 2");
    EXPECT_NE(device.device, "card 0");
    EXPECT_NE(device.device, "card 1");
  }
  EXPECT_EQ(state.devices.back().device, "card " + std::to_string(kMaxStoredDevices + 2));
}

TEST(OffsetStateTest, KeepsOnlyWhatWasLearned) {
  std::vector<LearnedOffset> all = GoodState().devices[0].offsets;
  all.push_back(Offset("a0:b1:c2", SubBand::k6g, RangingMode::kOneSided, 2618.0, 0,
                       OffsetSource::kPrior, false, 30.0));
  all.push_back(Offset("a0:b1:c2", SubBand::k5gHigh, RangingMode::kOneSided, 2600.0, 0,
                       OffsetSource::kSite, false, 0.0));
  const std::vector<LearnedOffset> kept = PersistableOffsets(all);
  ASSERT_EQ(kept.size(), 3u);
  for (const LearnedOffset& offset : kept) {
    EXPECT_NE(offset.source, OffsetSource::kPrior);
    EXPECT_NE(offset.source, OffsetSource::kSite);
  }
}

// Replaces the first occurrence of `from` in the good file's text by `to`.
std::string Edited(const std::string& from, const std::string& to) {
  std::string text = OffsetStateToJson(GoodState());
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

void ExpectRejected(const std::string& text, std::initializer_list<const char*> want) {
  auto parsed = ParseOffsetState(text, "offsets.json");
  ASSERT_FALSE(parsed.has_value()) << text;
  const std::string message = parsed.error().ToString();
  EXPECT_NE(message.find("offsets.json"), std::string::npos) << message;
  for (const char* fragment : want) {
    EXPECT_NE(message.find(fragment), std::string::npos)
        << message << " lacks '" << fragment << "'";
  }
}

TEST(OffsetStateTest, RejectsWhatIsNotJson) {
  ExpectRejected("", {"empty file"});
  ExpectRejected("  \n", {"empty file"});
  ExpectRejected("offsets: 3\n", {"not JSON"});
  ExpectRejected(std::string(64, '\0'), {"not JSON"});  // a torn write's zero-filled block
  ExpectRejected("[1, 2]", {"want an object"});
}

TEST(OffsetStateTest, RejectsATornFileAtEveryLength) {
  const std::string text = OffsetStateToJson(GoodState());
  const size_t end = text.find_last_not_of(" \n");
  for (size_t length = 1; length <= end; ++length) {
    auto parsed = ParseOffsetState(text.substr(0, length), "offsets.json");
    ASSERT_FALSE(parsed.has_value()) << "accepted the first " << length << " bytes";
  }
  ExpectRejected(text.substr(0, text.size() / 2), {"truncated"});
  ExpectRejected(text.substr(0, end), {"truncated"});
}

TEST(OffsetStateTest, RejectsAnotherFormatOrVersion) {
  ExpectRejected(Edited("\"rttloc-offsets\"", "\"rttloc-site\""),
                 {"format", "not an offsets state file"});
  ExpectRejected(Edited("\"version\": 4", "\"version\": 5"), {"version 5", "not supported"});
  ExpectRejected(Edited("\"version\": 4", "\"version\": 0"), {"version 0", "not supported"});
  ExpectRejected(Edited("\"version\": 4", "\"version\": \"4\""), {"version", "integer"});
  ExpectRejected(Edited("\"version\": 4,", ""), {"version", "missing"});
}

// Version 2 held one device's offsets, version 1 one unknown device's: both are read as a file of
// one device. Each version has its own keys.
TEST(OffsetStateTest, ReadsVersionsOneAndTwoAsOneDevice) {
  const std::string entries =
      "[{\"oui\": \"a0:b1:c2\", \"band\": \"2g4\", \"mode\": \"one_sided\", "
      "\"offset_m\": 2571.5, \"sd_m\": 0.5, \"n\": 900, \"source\": \"learned\", "
      "\"mismatch\": false}]";
  const std::string v2 =
      "{\"format\": \"rttloc-offsets\", \"version\": 2, \"site\": \"Box store\", "
      "\"device\": \"" +
      std::string(kIntel) + "\", \"written_usec\": 42, \"offsets\": " + entries + "}";
  auto parsed = ParseOffsetState(v2, "offsets.json");
  ASSERT_TRUE(parsed.has_value()) << parsed.error().ToString();
  EXPECT_EQ(parsed->site_name, "Box store");
  EXPECT_EQ(parsed->written_usec, 42u);
  ASSERT_EQ(parsed->devices.size(), 1u);
  EXPECT_EQ(parsed->devices[0].device, kIntel);
  EXPECT_EQ(parsed->devices[0].written_usec, 42u);
  ASSERT_EQ(parsed->devices[0].offsets.size(), 1u);
  EXPECT_EQ(parsed->devices[0].offsets[0].offset_m, 2571.5);

  const std::string device = "\"device\": \"" + std::string(kIntel) + "\", ";
  std::string v1 = v2;
  v1.replace(v1.find("\"version\": 2"), 12, "\"version\": 1");
  v1.replace(v1.find(device), device.size(), "");
  parsed = ParseOffsetState(v1, "offsets.json");
  ASSERT_TRUE(parsed.has_value()) << parsed.error().ToString();
  ASSERT_EQ(parsed->devices.size(), 1u);
  EXPECT_EQ(parsed->devices[0].device, "");
  EXPECT_EQ(parsed->devices[0].offsets.size(), 1u);

  std::string v2_without_device = v2;
  v2_without_device.replace(v2_without_device.find(device), device.size(), "");
  ExpectRejected(v2_without_device, {"device", "missing"});
  std::string v1_with_device = v2;
  v1_with_device.replace(v1_with_device.find("\"version\": 2"), 12, "\"version\": 1");
  ExpectRejected(v1_with_device, {"device", "unknown"});
  std::string v3_with_offsets = OffsetStateToJson(GoodState());
  v3_with_offsets.replace(v3_with_offsets.find("\"format\""), 0, "\"offsets\": [], ");
  ExpectRejected(v3_with_offsets, {"offsets", "unknown"});
}

// Version 4 gave each offset its places. A version 3 file may not name them, and its offsets are
// taken as learned at many places: as sure as they were when written.
TEST(OffsetStateTest, ReadsVersionThreeWithoutPlaces) {
  std::string v3 = Edited("\"version\": 4", "\"version\": 3");
  for (size_t at; (at = v3.find("\"places\": ")) != std::string::npos;) {
    v3.erase(at, v3.find(',', at) + 2 - at);
  }
  auto parsed = ParseOffsetState(v3, "offsets.json");
  ASSERT_TRUE(parsed.has_value()) << parsed.error().ToString();
  ASSERT_EQ(parsed->devices.size(), 2u);
  ASSERT_EQ(parsed->devices[0].offsets.size(), 3u);
  EXPECT_EQ(parsed->devices[0].offsets[0].places, kMostOffsetPlaces);
  EXPECT_EQ(parsed->devices[0].offsets[0].n, 345u);
  ExpectRejected(Edited("\"version\": 4", "\"version\": 3"),
                 {"devices[0].offsets[0].places", "unknown"});
  ExpectRejected(Edited("\"places\": 17,", ""), {"devices[0].offsets[0].places", "missing"});
  // More places than the learner counts mean no more than its most.
  auto many = ParseOffsetState(Edited("\"places\": 17", "\"places\": 5000"), "offsets.json");
  ASSERT_TRUE(many.has_value()) << many.error().ToString();
  EXPECT_EQ(many->devices[0].offsets[0].places, kMostOffsetPlaces);
}

TEST(OffsetStateTest, RejectsBadKeys) {
  ExpectRejected(Edited("\"a0:b1:c2\"", "\"a0:b1\""), {"devices[0].offsets[", ".oui"});
  ExpectRejected(Edited("\"5g-low\"", "\"5g\""), {"devices[0].offsets[", ".band"});
  ExpectRejected(Edited("\"one_sided\"", "\"one-sided\""), {"devices[0].offsets[", ".mode"});
  ExpectRejected(Edited("\"learned\"", "\"guessed\""),
                 {"devices[0].offsets[", ".source", "guessed"});
  ExpectRejected(Edited("\"learned\"", "\"site\""), {".source", "not a learned offset"});
  ExpectRejected(Edited("\"mismatch\": false", "\"mismatch\": 0"), {".mismatch", "true or false"});
  ExpectRejected(Edited("\"n\": 345,", ""), {"devices[0].offsets[0].n", "missing"});
  ExpectRejected(Edited("\"n\": 345", "\"n\": 345, \"extra\": 1"),
                 {"devices[0].offsets[0].extra", "unknown"});
  ExpectRejected(Edited("\"site\"", "\"sitename\""), {"site", "missing"});
  ExpectRejected(Edited("\"offsets\": [", "\"offsets\": 3, \"x\": ["),
                 {"devices[0].offsets", "array"});
  ExpectRejected(Edited("\"devices\": [", "\"devices\": 3, \"x\": ["), {"devices", "array"});
  ExpectRejected(Edited("\"device\": \"iwlwifi", "\"device\": 7, \"y\": \"iwlwifi"),
                 {"devices[0].device"});
  ExpectRejected(Edited("\"device\": \"iwlwifi", "\"name\": \"iwlwifi"),
                 {"devices[0].device", "missing"});
}

TEST(OffsetStateTest, RejectsNumbersOutOfRange) {
  ExpectRejected(Edited("2612.123456789012", "3500.5"),
                 {"devices[0].offsets[0].offset_m", "0..3000"});
  ExpectRejected(Edited("2612.123456789012", "-1"), {"devices[0].offsets[0].offset_m", "0..3000"});
  ExpectRejected(Edited("-0.73", "150"), {"devices[0].offsets[2].offset_m", "-100..100"});
  ExpectRejected(Edited("1.25", "-0.5"), {"devices[0].offsets[0].sd_m", "0..1000"});
  ExpectRejected(Edited("\"n\": 345", "\"n\": -3"), {"devices[0].offsets[0].n", ">= 0"});
  ExpectRejected(Edited("\"n\": 345", "\"n\": 3.5"), {"devices[0].offsets[0].n", "integer"});
  ExpectRejected(Edited("\"places\": 17", "\"places\": -1"),
                 {"devices[0].offsets[0].places", ">= 0"});
  ExpectRejected(Edited("\"places\": 17", "\"places\": 1.5"),
                 {"devices[0].offsets[0].places", "integer"});
  ExpectRejected(Edited("1764000000000000", "-5"), {"devices[1].written_usec", ">= 0"});
  ExpectRejected(Edited("\"written_usec\": 1765000000123456\n}", "\"written_usec\": -5\n}"),
                 {"written_usec", ">= 0"});
  ExpectRejected(Edited("1.25", "1e999"), {"not JSON", "overflow"});  // not a finite double
  ExpectRejected(Edited("1.25", "\"1.25\""), {"devices[0].offsets[0].sd_m", "number"});
}

TEST(OffsetStateTest, RejectsBadRssiP0s) {
  ExpectRejected(Edited("\"ap\": \"ap-7\"", "\"ap\": \"\""),
                 {"devices[0].rssi_p0[1].ap", "site AP id"});
  ExpectRejected(Edited("\"band\": \"2.4GHz\"", "\"band\": \"2g4\""),
                 {"devices[0].rssi_p0[1].band", "not a band family"});
  ExpectRejected(Edited("-19.5", "45.0"), {"devices[0].rssi_p0[1].p0_dbm", "-120..30"});
  ExpectRejected(Edited("\"sd_db\": 0.75", "\"sd_db\": -1"),
                 {"devices[0].rssi_p0[1].sd_db", "0..100"});
  ExpectRejected(Edited("\"n\": 240", "\"n\": -2"), {"devices[0].rssi_p0[1].n", ">= 0"});
  ExpectRejected(Edited("\"n\": 240", "\"n\": 240, \"x\": 1"),
                 {"devices[0].rssi_p0[1].x", "unknown"});
  ExpectRejected(Edited("\"rssi_p0\": [", "\"rssi_p0\": 5, \"z\": ["),
                 {"devices[0].rssi_p0", "array"});
  ExpectRejected(Edited("\"ap\": \"ap-7\",\n     \"band\": \"2.4GHz\"",
                        "\"ap\": \"*\",\n     \"band\": \"5GHz\""),
                 {"devices[0].rssi_p0[1]", "duplicate of devices[0].rssi_p0[0]", "* 5GHz"});
}

TEST(OffsetStateTest, RejectsDuplicateKeysAndDevices) {
  OffsetState state = GoodState();
  std::vector<LearnedOffset>& offsets = state.devices[0].offsets;
  offsets.push_back(offsets[1]);
  offsets.back().offset_m = 460.0;
  ExpectRejected(
      OffsetStateToJson(state),
      {"devices[0].offsets[3]", "duplicate of devices[0].offsets[1]", "a0:b1:c2 2g4 one_sided"});
  state = GoodState();
  state.devices.push_back(state.devices[0]);
  ExpectRejected(OffsetStateToJson(state),
                 {"devices[2].device", "duplicate of devices[0]", "iwlwifi 72.daa05125.0"});
}

}  // namespace
}  // namespace rttloc::core
