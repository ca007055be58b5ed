#include "core/band.h"

#include <gtest/gtest.h>

namespace rttloc::core {
namespace {

TEST(SubBandTest, ChannelCentresMapToTheirSubBands) {
  EXPECT_EQ(SubBandFromFrequency(2412), SubBand::k2g4);
  EXPECT_EQ(SubBandFromFrequency(2484), SubBand::k2g4);
  EXPECT_EQ(SubBandFromFrequency(5180), SubBand::k5gLow);   // channel 36
  EXPECT_EQ(SubBandFromFrequency(5240), SubBand::k5gLow);   // channel 48
  EXPECT_EQ(SubBandFromFrequency(5260), SubBand::k5gDfs);   // channel 52
  EXPECT_EQ(SubBandFromFrequency(5320), SubBand::k5gDfs);   // channel 64
  EXPECT_EQ(SubBandFromFrequency(5500), SubBand::k5gDfs);   // channel 100
  EXPECT_EQ(SubBandFromFrequency(5720), SubBand::k5gDfs);   // channel 144
  EXPECT_EQ(SubBandFromFrequency(5745), SubBand::k5gHigh);  // channel 149
  EXPECT_EQ(SubBandFromFrequency(5885), SubBand::k5gHigh);  // channel 177
  EXPECT_EQ(SubBandFromFrequency(5955), SubBand::k6g);
}

TEST(SubBandTest, EdgesBelongToTheDocumentedSide) {
  EXPECT_EQ(SubBandFromFrequency(5150), SubBand::k5gLow);
  EXPECT_EQ(SubBandFromFrequency(5249), SubBand::k5gLow);
  EXPECT_EQ(SubBandFromFrequency(5250), SubBand::k5gDfs);
  EXPECT_EQ(SubBandFromFrequency(5730), SubBand::k5gDfs);
  EXPECT_EQ(SubBandFromFrequency(5735), SubBand::k5gHigh);
  EXPECT_EQ(SubBandFromFrequency(5895), SubBand::k5gHigh);
  EXPECT_EQ(SubBandFromFrequency(5925), SubBand::k6g);
  EXPECT_EQ(SubBandFromFrequency(7125), SubBand::k6g);
}

TEST(SubBandTest, FrequenciesOutsideWifiHaveNoSubBand) {
  EXPECT_FALSE(SubBandFromFrequency(0).has_value());
  EXPECT_FALSE(SubBandFromFrequency(2399).has_value());
  EXPECT_FALSE(SubBandFromFrequency(2501).has_value());
  EXPECT_FALSE(SubBandFromFrequency(5149).has_value());
  EXPECT_FALSE(SubBandFromFrequency(5732).has_value());
  EXPECT_FALSE(SubBandFromFrequency(5900).has_value());
  EXPECT_FALSE(SubBandFromFrequency(7126).has_value());
}

TEST(SubBandTest, NamesRoundTripAndUnknownNamesAreRejected) {
  for (SubBand sub_band : kAllSubBands) {
    auto parsed = ParseSubBand(SubBandName(sub_band));
    ASSERT_TRUE(parsed.has_value());
    EXPECT_EQ(*parsed, sub_band);
  }
  auto bad = ParseSubBand("5g");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("'5g'"), std::string::npos);
}

TEST(SubBandTest, FamiliesAndDfs) {
  EXPECT_EQ(FamilyOf(SubBand::k2g4), BandFamily::k2g4);
  EXPECT_EQ(FamilyOf(SubBand::k5gLow), BandFamily::k5g);
  EXPECT_EQ(FamilyOf(SubBand::k5gDfs), BandFamily::k5g);
  EXPECT_EQ(FamilyOf(SubBand::k5gHigh), BandFamily::k5g);
  EXPECT_EQ(FamilyOf(SubBand::k6g), BandFamily::k6g);
  EXPECT_TRUE(IsDfs(SubBand::k5gDfs));
  EXPECT_FALSE(IsDfs(SubBand::k5gHigh));
}

TEST(SubBandTest, AnAssumedChannelMustBeAWiFiOne) {
  EXPECT_TRUE(CheckAssumedChannel(5180, 80));
  EXPECT_TRUE(CheckAssumedChannel(2412, 20));
  auto off_channel = CheckAssumedChannel(5000, 80);
  ASSERT_FALSE(off_channel);
  EXPECT_EQ(off_channel.error().message, "freq_mhz 5000 is not a Wi-Fi channel");
  auto no_width = CheckAssumedChannel(5180, 0);
  ASSERT_FALSE(no_width);
  EXPECT_EQ(no_width.error().message, "bw_mhz must be 1..320");
  EXPECT_FALSE(CheckAssumedChannel(5180, 321));
}

}  // namespace
}  // namespace rttloc::core
