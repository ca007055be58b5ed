#include "core/offset_state.h"

#include <gtest/gtest.h>

#include <string>

namespace rttloc::core {
namespace {

LearnedOffset Offset(const char* oui, SubBand band, RangingMode mode, double offset_m, size_t n,
                     OffsetSource source, bool mismatch, double sd_m) {
  LearnedOffset offset;
  offset.key = {*ParseOui(oui), band, mode};
  offset.offset_m = offset_m;
  offset.n = n;
  offset.source = source;
  offset.mismatch = mismatch;
  offset.sd_m = sd_m;
  return offset;
}

OffsetState GoodState() {
  OffsetState state;
  state.site_name = "Box store";
  state.device = "iwlwifi 72.daa05125.0 ty-a0-gf-a0-72.uc";
  state.written_usec = 1'765'000'000'123'456;
  state.offsets = {
      Offset("a0:b1:c2", SubBand::k5gLow, RangingMode::kOneSided, 2612.123456789012, 345,
             OffsetSource::kLearned, false, 1.25),
      Offset("a0:b1:c2", SubBand::k2g4, RangingMode::kOneSided, 451.5, 60,
             OffsetSource::kInitialised, true, 30.0),
      Offset("00:11:22", SubBand::k5gDfs, RangingMode::kTwoSided, -0.73, 12,
             OffsetSource::kRestored, false, 0.5),
  };
  return state;
}

TEST(OffsetStateTest, RoundTripsExactly) {
  const OffsetState state = GoodState();
  const std::string text = OffsetStateToJson(state);
  auto parsed = ParseOffsetState(text, "offsets.json");
  ASSERT_TRUE(parsed.has_value()) << parsed.error().ToString();
  EXPECT_EQ(parsed->site_name, state.site_name);
  EXPECT_EQ(parsed->device, state.device);
  EXPECT_EQ(parsed->written_usec, state.written_usec);
  ASSERT_EQ(parsed->offsets.size(), state.offsets.size());
  for (size_t i = 0; i < state.offsets.size(); ++i) {
    const LearnedOffset& want = state.offsets[i];
    const LearnedOffset& got = parsed->offsets[i];
    EXPECT_EQ(got.key, want.key);
    EXPECT_EQ(got.offset_m, want.offset_m);  // bit for bit
    EXPECT_EQ(got.sd_m, want.sd_m);
    EXPECT_EQ(got.n, want.n);
    EXPECT_EQ(got.source, want.source);
    EXPECT_EQ(got.mismatch, want.mismatch);
  }
  EXPECT_EQ(OffsetStateToJson(*parsed), text);
}

TEST(OffsetStateTest, WritesVersionTwoWithFormatSiteDeviceAndTime) {
  const std::string text = OffsetStateToJson(GoodState());
  EXPECT_NE(text.find("\"format\": \"rttloc-offsets\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"version\": 2"), std::string::npos) << text;
  EXPECT_NE(text.find("\"site\": \"Box store\""), std::string::npos) << text;
  EXPECT_NE(text.find("\"device\": \"iwlwifi 72.daa05125.0 ty-a0-gf-a0-72.uc\""), std::string::npos)
      << text;
  EXPECT_NE(text.find("\"written_usec\": 1765000000123456"), std::string::npos) << text;
  EXPECT_EQ(text.back(), '\n');
}

TEST(OffsetStateTest, AnEmptyListIsValid) {
  OffsetState state;
  state.site_name = "Lab";
  auto parsed = ParseOffsetState(OffsetStateToJson(state), "s");
  ASSERT_TRUE(parsed.has_value()) << parsed.error().ToString();
  EXPECT_TRUE(parsed->offsets.empty());
}

TEST(OffsetStateTest, KeepsOnlyWhatWasLearned) {
  std::vector<LearnedOffset> all = GoodState().offsets;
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
  ExpectRejected(Edited("\"version\": 2", "\"version\": 3"), {"version 3", "not supported"});
  ExpectRejected(Edited("\"version\": 2", "\"version\": 0"), {"version 0", "not supported"});
  ExpectRejected(Edited("\"version\": 2", "\"version\": \"2\""), {"version", "integer"});
  ExpectRejected(Edited("\"version\": 2,", ""), {"version", "missing"});
}

// Version 1 files, written before the device was recorded, are read with the device unknown; a
// version 2 file must name it (empty when the backend could not tell), and version 1 must not.
TEST(OffsetStateTest, ReadsVersionOneWithoutADevice) {
  const std::string device = "\"device\": \"iwlwifi 72.daa05125.0 ty-a0-gf-a0-72.uc\",";
  std::string v1 = Edited("\"version\": 2", "\"version\": 1");
  v1.replace(v1.find(device), device.size(), "");
  auto parsed = ParseOffsetState(v1, "offsets.json");
  ASSERT_TRUE(parsed.has_value()) << parsed.error().ToString();
  EXPECT_EQ(parsed->device, "");
  EXPECT_EQ(parsed->offsets.size(), 3u);
  ExpectRejected(Edited("\"version\": 2", "\"version\": 1"), {"device", "unknown"});
  ExpectRejected(Edited(device, ""), {"device", "missing"});
  ExpectRejected(Edited(device, "\"device\": 7,"), {"device"});
}

TEST(OffsetStateTest, RejectsBadKeys) {
  ExpectRejected(Edited("\"a0:b1:c2\"", "\"a0:b1\""), {"offsets[", ".oui"});
  ExpectRejected(Edited("\"5g-low\"", "\"5g\""), {"offsets[", ".band"});
  ExpectRejected(Edited("\"one_sided\"", "\"one-sided\""), {"offsets[", ".mode"});
  ExpectRejected(Edited("\"learned\"", "\"guessed\""), {"offsets[", ".source", "guessed"});
  ExpectRejected(Edited("\"learned\"", "\"site\""), {".source", "not a learned offset"});
  ExpectRejected(Edited("\"mismatch\": false", "\"mismatch\": 0"), {".mismatch", "true or false"});
  ExpectRejected(Edited("\"n\": 345,", ""), {"offsets[0].n", "missing"});
  ExpectRejected(Edited("\"n\": 345", "\"n\": 345, \"extra\": 1"), {"offsets[0].extra", "unknown"});
  ExpectRejected(Edited("\"site\"", "\"sitename\""), {"site", "missing"});
  ExpectRejected(Edited("\"offsets\": [", "\"offsets\": 3, \"x\": ["), {"offsets", "array"});
}

TEST(OffsetStateTest, RejectsNumbersOutOfRange) {
  ExpectRejected(Edited("2612.123456789012", "3500.5"), {"offsets[0].offset_m", "0..3000"});
  ExpectRejected(Edited("2612.123456789012", "-1"), {"offsets[0].offset_m", "0..3000"});
  ExpectRejected(Edited("-0.73", "150"), {"offsets[2].offset_m", "-100..100"});
  ExpectRejected(Edited("1.25", "-0.5"), {"offsets[0].sd_m", "0..1000"});
  ExpectRejected(Edited("\"n\": 345", "\"n\": -3"), {"offsets[0].n", ">= 0"});
  ExpectRejected(Edited("\"n\": 345", "\"n\": 3.5"), {"offsets[0].n", "integer"});
  ExpectRejected(Edited("1765000000123456", "-5"), {"written_usec"});
  ExpectRejected(Edited("1.25", "1e999"), {"not JSON", "overflow"});  // not a finite double
  ExpectRejected(Edited("1.25", "\"1.25\""), {"offsets[0].sd_m", "number"});
}

TEST(OffsetStateTest, RejectsDuplicateKeys) {
  OffsetState state = GoodState();
  state.offsets.push_back(state.offsets[1]);
  state.offsets.back().offset_m = 460.0;
  ExpectRejected(OffsetStateToJson(state),
                 {"offsets[3]", "duplicate of offsets[1]", "a0:b1:c2 2g4 one_sided"});
}

}  // namespace
}  // namespace rttloc::core
