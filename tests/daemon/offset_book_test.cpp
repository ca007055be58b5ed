#include "daemon/offset_book.h"

#include <gtest/gtest.h>

#include <memory>
#include <optional>
#include <string>

#include "tests/core/test_sites.h"

namespace rttloc::daemon {
namespace {

using core::LearnedOffset;
using core::OffsetKey;
using core::OffsetSource;
using core::RangingMode;
using core::SubBand;

const OffsetKey kLow{*core::ParseOui("a0:b1:c2"), SubBand::k5gLow, RangingMode::kOneSided};
const OffsetKey k2g4{*core::ParseOui("a0:b1:c2"), SubBand::k2g4, RangingMode::kOneSided};
const OffsetKey kSiteKey{*core::ParseOui("a0:b1:c2"), SubBand::k5gHigh, RangingMode::kOneSided};
constexpr const char* kIntel = "iwlwifi 72.daa05125.0";
constexpr const char* kQualcomm = "ath11k_pci WLAN.HSP.1.1";

LearnedOffset Learned(const OffsetKey& key, double offset_m) {
  LearnedOffset offset;
  offset.key = key;
  offset.offset_m = offset_m;
  offset.n = 900;
  offset.sd_m = 0.5;
  offset.source = OffsetSource::kLearned;
  return offset;
}

class OffsetBookTest : public ::testing::Test {
 protected:
  OffsetBookTest() {
    core::Site site = core::testing::OpenSite(20, 20);
    site.name = "Box store";
    site.aps = {core::testing::MakeAp("a", 0, 0, 2.5, {"a0:b1:c2:00:00:01"}),
                core::testing::MakeAp("b", 20, 0, 2.5, {"a0:b1:c2:00:00:02"}),
                core::testing::MakeAp("c", 10, 20, 2.5, {"a0:b1:c2:00:00:03"})};
    site.offsets = {{kSiteKey, 2600.0}};
    pipeline_ = core::Pipeline::Create(site, core::PipelineOptions{}).value();
    stored_.site_name = "Box store";
    core::PutDeviceOffsets(stored_, kIntel, 20, {Learned(kLow, 2611.75)});
    core::PutDeviceOffsets(stored_, kQualcomm, 10, {Learned(kLow, 2491.5)});
  }

  // The pipeline's offset for `key` and where it came from; nullopt if it has none.
  std::optional<LearnedOffset> InUse(const OffsetKey& key) const {
    for (const LearnedOffset& offset : pipeline_->Offsets()) {
      if (offset.key == key) return offset;
    }
    return std::nullopt;
  }

  static const core::DeviceOffsets* Saved(const core::OffsetState& state,
                                          const std::string& device) {
    for (const core::DeviceOffsets& entry : state.devices) {
      if (entry.device == device) return &entry;
    }
    return nullptr;
  }

  std::unique_ptr<core::Pipeline> pipeline_;
  core::OffsetState stored_;
};

TEST_F(OffsetBookTest, RestoresTheDevicesOwnOffsetsOnceTheBackendKnowsIt) {
  OffsetBook book(stored_, "offsets.json");
  OffsetBook::Change change = book.Sync(std::nullopt, *pipeline_, 100);
  EXPECT_TRUE(change.infos.empty());
  EXPECT_FALSE(book.device().has_value());
  EXPECT_FALSE(InUse(kLow).has_value());

  change = book.Sync(std::string(kQualcomm), *pipeline_, 100);
  ASSERT_EQ(change.infos.size(), 1u);
  EXPECT_EQ(change.infos[0], "restored 1 learned offsets from offsets.json (Wi-Fi device '" +
                                 std::string(kQualcomm) + "')");
  EXPECT_TRUE(change.warnings.empty());
  EXPECT_FALSE(change.stored_changed);
  EXPECT_EQ(book.device(), kQualcomm);
  ASSERT_TRUE(InUse(kLow).has_value());
  EXPECT_EQ(InUse(kLow)->offset_m, 2491.5);
  EXPECT_EQ(InUse(kLow)->source, OffsetSource::kRestored);

  // The same device again changes nothing.
  change = book.Sync(std::string(kQualcomm), *pipeline_, 200);
  EXPECT_TRUE(change.infos.empty() && change.warnings.empty() && !change.stored_changed);
}

TEST_F(OffsetBookTest, ADeviceChangeKeepsWhatWasLearnedForTheFormerAndRestoresTheLatters) {
  OffsetBook book(stored_, "offsets.json");
  book.Sync(std::string(kIntel), *pipeline_, 100);
  EXPECT_EQ(InUse(kLow)->offset_m, 2611.75);
  pipeline_->RestoreOffsets({Learned(k2g4, 2571.25)});  // as if learned since
  // The interface goes away: nothing changes until the next one is known.
  EXPECT_FALSE(book.Sync(std::nullopt, *pipeline_, 150).stored_changed);

  OffsetBook::Change change = book.Sync(std::string(kQualcomm), *pipeline_, 200);
  EXPECT_TRUE(change.stored_changed);
  ASSERT_EQ(change.warnings.size(), 1u);
  EXPECT_NE(change.warnings[0].find("changed from '" + std::string(kIntel) + "' to '" +
                                    std::string(kQualcomm) + "'"),
            std::string::npos)
      << change.warnings[0];
  EXPECT_EQ(InUse(kLow)->offset_m, 2491.5);
  EXPECT_FALSE(InUse(k2g4).has_value()) << "the former device's offset is still in use";
  ASSERT_TRUE(InUse(kSiteKey).has_value());
  EXPECT_EQ(InUse(kSiteKey)->source, OffsetSource::kSite);  // the site's are not forgotten

  const core::OffsetState saved = book.ToSave(*pipeline_, 300);
  EXPECT_EQ(saved.site_name, "Box store");
  EXPECT_EQ(saved.written_usec, 300u);
  ASSERT_EQ(saved.devices.size(), 2u);
  const core::DeviceOffsets* intel = Saved(saved, kIntel);
  ASSERT_NE(intel, nullptr);
  EXPECT_EQ(intel->written_usec, 200u);
  ASSERT_EQ(intel->offsets.size(), 2u);  // what it restored and what it learned, not the site's
  EXPECT_EQ(intel->offsets[0].key, k2g4);
  EXPECT_EQ(intel->offsets[0].offset_m, 2571.25);
  EXPECT_EQ(intel->offsets[1].offset_m, 2611.75);
  const core::DeviceOffsets* qualcomm = Saved(saved, kQualcomm);
  ASSERT_NE(qualcomm, nullptr);
  EXPECT_EQ(qualcomm->written_usec, 300u);
  ASSERT_EQ(qualcomm->offsets.size(), 1u);
  EXPECT_EQ(qualcomm->offsets[0].offset_m, 2491.5);

  // And back: the first card's two offsets return.
  change = book.Sync(std::string(kIntel), *pipeline_, 400);
  EXPECT_TRUE(change.stored_changed);
  EXPECT_EQ(InUse(k2g4)->offset_m, 2571.25);
  EXPECT_EQ(InUse(kLow)->offset_m, 2611.75);
}

// A device's receiver has its own levels: RSSI P0s are kept per device as offsets are.
TEST_F(OffsetBookTest, RssiP0sAreKeptPerDeviceToo) {
  stored_.devices[0].rssi_p0 = {{"*", core::BandFamily::k5g, -25.5, 4.0, 100},
                                {"b", core::BandFamily::k5g, -23.25, 0.75, 300},
                                {"gone", core::BandFamily::k5g, -20.0, 0.5, 50}};
  OffsetBook book(stored_, "offsets.json");
  const OffsetBook::Change change = book.Sync(std::string(kIntel), *pipeline_, 100);
  ASSERT_EQ(change.infos.size(), 1u);
  EXPECT_NE(change.infos[0].find("), and 2 RSSI P0s"), std::string::npos) << change.infos[0];
  std::vector<core::LearnedP0> p0s = pipeline_->RssiP0s();
  ASSERT_EQ(p0s.size(), 2u);  // the site has no AP "gone"
  EXPECT_EQ(p0s[0].ap_index, -1);
  EXPECT_EQ(p0s[0].p0_dbm, -25.5);
  EXPECT_EQ(p0s[1].ap_index, 1);
  EXPECT_EQ(p0s[1].p0_dbm, -23.25);

  book.Sync(std::string(kQualcomm), *pipeline_, 200);
  EXPECT_TRUE(pipeline_->RssiP0s().empty());
  const core::OffsetState saved = book.ToSave(*pipeline_, 300);
  const core::DeviceOffsets* intel = Saved(saved, kIntel);
  ASSERT_NE(intel, nullptr);
  ASSERT_EQ(intel->rssi_p0.size(), 2u);
  EXPECT_EQ(intel->rssi_p0[1].ap, "b");
  EXPECT_EQ(intel->rssi_p0[1].p0_dbm, -23.25);
  EXPECT_TRUE(Saved(saved, kQualcomm)->rssi_p0.empty());
}

TEST_F(OffsetBookTest, ANewDeviceLearnsFromNothingAndTheOthersAreKept) {
  OffsetBook book(stored_, "offsets.json");
  const OffsetBook::Change change = book.Sync(std::string("mt7921e 20230526"), *pipeline_, 100);
  ASSERT_EQ(change.infos.size(), 1u);
  EXPECT_EQ(change.infos[0],
            "offsets.json holds no offsets learned with Wi-Fi device 'mt7921e 20230526' (only "
            "with '" +
                std::string(kIntel) + "', '" + std::string(kQualcomm) +
                "', which are kept): learning starts again");
  EXPECT_FALSE(InUse(kLow).has_value());
  const core::OffsetState saved = book.ToSave(*pipeline_, 300);
  ASSERT_EQ(saved.devices.size(), 3u);
  EXPECT_EQ(Saved(saved, kIntel)->offsets.size(), 1u);
  EXPECT_EQ(Saved(saved, kQualcomm)->offsets.size(), 1u);
  ASSERT_NE(Saved(saved, "mt7921e 20230526"), nullptr);
}

// A version-1 file's offsets (device unknown) become the first known device's; a driver that does
// not say its name is taken for whichever device is known, before or after.
TEST_F(OffsetBookTest, AnUnknownDeviceIsTakenForTheKnownOne) {
  core::OffsetState version1{"Box store", 5, {{"", 5, {Learned(kLow, 2600.5)}, {}}}};
  OffsetBook book(version1, "offsets.json");
  OffsetBook::Change change = book.Sync(std::string(kIntel), *pipeline_, 100);
  ASSERT_EQ(change.infos.size(), 1u);
  EXPECT_NE(change.infos[0].find("did not say which: now kept for '" + std::string(kIntel) + "'"),
            std::string::npos)
      << change.infos[0];
  EXPECT_TRUE(change.stored_changed);  // the file should say whose they are
  EXPECT_EQ(InUse(kLow)->offset_m, 2600.5);
  core::OffsetState saved = book.ToSave(*pipeline_, 200);
  ASSERT_EQ(saved.devices.size(), 1u);
  EXPECT_EQ(saved.devices[0].device, kIntel);

  change = book.Sync(std::string(""), *pipeline_, 300);
  EXPECT_FALSE(change.stored_changed);
  EXPECT_EQ(book.device(), kIntel);
  EXPECT_EQ(InUse(kLow)->offset_m, 2600.5);

  OffsetBook unknown_first(stored_, "offsets.json");
  unknown_first.Sync(std::string(""), *pipeline_, 100);  // the latest device's: the Intel's
  EXPECT_EQ(InUse(kLow)->offset_m, 2611.75);
  change = unknown_first.Sync(std::string(kQualcomm), *pipeline_, 200);
  EXPECT_FALSE(change.stored_changed);
  EXPECT_EQ(unknown_first.device(), kQualcomm);
  EXPECT_EQ(InUse(kLow)->offset_m, 2611.75);
}

TEST_F(OffsetBookTest, ForgetForgetsEveryDevicesOffsetsButTheSites) {
  OffsetBook book(stored_, "offsets.json");
  book.Sync(std::string(kIntel), *pipeline_, 100);
  pipeline_->RestoreOffsets({Learned(k2g4, 2571.25)});
  EXPECT_EQ(book.Forget(*pipeline_), 3u);  // the Intel's two in use, the Qualcomm's stored one
  EXPECT_FALSE(InUse(kLow).has_value());
  EXPECT_FALSE(InUse(k2g4).has_value());
  EXPECT_EQ(InUse(kSiteKey)->source, OffsetSource::kSite);
  const core::OffsetState saved = book.ToSave(*pipeline_, 200);
  ASSERT_EQ(saved.devices.size(), 1u);
  EXPECT_EQ(saved.devices[0].device, kIntel);
  EXPECT_TRUE(saved.devices[0].offsets.empty());
  // Nothing comes back when the other device does.
  book.Sync(std::string(kQualcomm), *pipeline_, 300);
  EXPECT_FALSE(InUse(kLow).has_value());

  OffsetBook before_the_device(stored_, "offsets.json");
  EXPECT_EQ(before_the_device.Forget(*pipeline_), 2u);
  EXPECT_TRUE(before_the_device.ToSave(*pipeline_, 400).devices.empty());
  before_the_device.Sync(std::string(kIntel), *pipeline_, 500);
  EXPECT_FALSE(InUse(kLow).has_value());
}

TEST_F(OffsetBookTest, WithoutAStateFileOnlyTheDeviceIsTracked) {
  OffsetBook book;
  const OffsetBook::Change change = book.Sync(std::string(kIntel), *pipeline_, 100);
  EXPECT_TRUE(change.infos.empty());
  EXPECT_EQ(book.device(), kIntel);
  EXPECT_FALSE(InUse(kLow).has_value());
  pipeline_->RestoreOffsets({Learned(k2g4, 2571.25)});
  const core::OffsetState saved = book.ToSave(*pipeline_, 300);
  ASSERT_EQ(saved.devices.size(), 1u);
  EXPECT_EQ(saved.devices[0].device, kIntel);
  EXPECT_EQ(saved.devices[0].offsets.size(), 1u);
}

}  // namespace
}  // namespace rttloc::daemon
