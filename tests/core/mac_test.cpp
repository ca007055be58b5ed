#include "core/mac.h"

#include <gtest/gtest.h>

namespace rttloc::core {
namespace {

TEST(MacTest, ParsesAndFormats) {
  auto mac = ParseMac("A0:b1:C2:00:0f:ff");
  ASSERT_TRUE(mac.has_value());
  EXPECT_EQ(mac->ToString(), "a0:b1:c2:00:0f:ff");
  EXPECT_EQ(mac->ToHex12(), "a0b1c2000fff");
  EXPECT_EQ(mac->oui().ToString(), "a0:b1:c2");
  EXPECT_EQ(mac->ToU64(), 0xa0b1c2000fffULL);
  auto dashed = ParseMac("a0-b1-c2-00-0f-ff");
  ASSERT_TRUE(dashed.has_value());
  EXPECT_EQ(*dashed, *mac);
}

TEST(MacTest, RejectsMalformedAddresses) {
  for (const char* text : {"", "a0:b1:c2:00:0f", "a0:b1:c2:00:0f:ff:00", "a0:b1:c2:00:0f:fg",
                           "a0:b1-c2:00:0f:ff", "a0b1c2000fff", " a0:b1:c2:00:0f:f"}) {
    auto mac = ParseMac(text);
    EXPECT_FALSE(mac.has_value()) << text;
    if (!mac) {
      EXPECT_NE(mac.error().message.find("MAC address"), std::string::npos);
    }
  }
}

TEST(MacTest, ParsesOuis) {
  auto oui = ParseOui("f8:1A:2b");
  ASSERT_TRUE(oui.has_value());
  EXPECT_EQ(oui->ToString(), "f8:1a:2b");
  EXPECT_FALSE(ParseOui("f8:1a").has_value());
  EXPECT_FALSE(ParseOui("f8:1a:2b:00").has_value());
}

}  // namespace
}  // namespace rttloc::core
