#include "nl80211/attr.h"

#include <gtest/gtest.h>

#include "nl80211/netlink.h"

namespace rttloc::nl80211 {
namespace {

constexpr AttrRule kRules[] = {
    {1, AttrKind::kU32, "A_U32", true},
    {2, AttrKind::kMac, "A_MAC"},
    {3, AttrKind::kString, "A_STRING", false, false, 8},
    {4, AttrKind::kNested, "A_NEST"},
    {5, AttrKind::kU8, "A_U8", false, true},
    {6, AttrKind::kFlag, "A_FLAG"},
};

TEST(AttrWriterTest, WritesLittleEndianTlvsPaddedToFourBytes) {
  AttrWriter w;
  w.PutU8(5, 0xab);
  w.PutU32(1, 0x01020304);
  EXPECT_EQ(w.bytes(), (Bytes{5, 0, 5, 0, 0xab, 0, 0, 0, 8, 0, 1, 0, 4, 3, 2, 1}));
}

TEST(AttrWriterTest, NestedLengthCoversChildrenAndSetsNestedFlag) {
  AttrWriter w;
  const size_t nest = w.BeginNested(4);
  w.PutFlag(6);
  w.PutU8(5, 1);
  w.EndNested(nest);
  ASSERT_EQ(w.bytes().size(), 4u + 4u + 8u);
  EXPECT_EQ(w.bytes()[0], 16);
  EXPECT_EQ(w.bytes()[3], 0x80);
  auto set = AttrSet::Parse(w.bytes(), kRules, "t");
  ASSERT_FALSE(set.has_value());  // A_U32 is required
  auto inner = SplitAttrs(ByteView(w.bytes()).subspan(4), "inner");
  ASSERT_TRUE(inner.has_value());
  ASSERT_EQ(inner->size(), 2u);
  EXPECT_EQ((*inner)[1].type, 5);
  EXPECT_EQ((*inner)[1].payload[0], 1);
}

TEST(AttrSetTest, ReadsKnownAttributesAndIgnoresUnknownOnes) {
  AttrWriter w;
  w.PutU32(1, 4242);
  w.PutU64(99, 7);  // unknown to the rules
  w.PutMac(2, *core::ParseMac("02:00:00:00:01:00"));
  w.PutString(3, "wlan0");
  w.PutU8(5, 1);
  w.PutU8(5, 2);
  auto set = AttrSet::Parse(w.bytes(), kRules, "t");
  ASSERT_TRUE(set.has_value()) << set.error().ToString();
  EXPECT_EQ(set->U32(1), 4242u);
  EXPECT_EQ(set->Mac(2).ToString(), "02:00:00:00:01:00");
  EXPECT_EQ(set->String(3), "wlan0");
  EXPECT_EQ(set->All(5).size(), 2u);
  EXPECT_FALSE(set->Has(6));
  EXPECT_FALSE(set->Has(99));
}

TEST(AttrSetTest, RejectsDuplicateOfANonRepeatedAttribute) {
  AttrWriter w;
  w.PutU32(1, 1);
  w.PutU32(1, 2);
  auto set = AttrSet::Parse(w.bytes(), kRules, "msg");
  ASSERT_FALSE(set.has_value());
  EXPECT_EQ(set.error().message, "msg: A_U32: duplicate attribute");
}

TEST(AttrSetTest, RejectsOversizedAndUndersizedScalars) {
  AttrWriter big;
  big.PutU64(1, 1);
  auto a = AttrSet::Parse(big.bytes(), kRules, "msg");
  ASSERT_FALSE(a.has_value());
  EXPECT_EQ(a.error().message, "msg: A_U32: u32 with 8 bytes (want 4)");
  AttrWriter mac;
  mac.PutU32(1, 1);
  mac.PutU32(2, 1);
  auto b = AttrSet::Parse(mac.bytes(), kRules, "msg");
  ASSERT_FALSE(b.has_value());
  EXPECT_EQ(b.error().message, "msg: A_MAC: MAC address with 4 bytes (want 6)");
}

TEST(AttrSetTest, RejectsMissingRequiredAttribute) {
  AttrWriter w;
  w.PutFlag(6);
  auto set = AttrSet::Parse(w.bytes(), kRules, "msg");
  ASSERT_FALSE(set.has_value());
  EXPECT_EQ(set.error().message, "msg: missing attribute A_U32");
}

TEST(AttrSetTest, RejectsOverlongOrUnterminatedStrings) {
  AttrWriter w;
  w.PutU32(1, 1);
  w.PutString(3, "much-too-long");
  auto a = AttrSet::Parse(w.bytes(), kRules, "msg");
  ASSERT_FALSE(a.has_value());
  EXPECT_EQ(a.error().message, "msg: A_STRING: 14 bytes (at most 8)");
  AttrWriter raw;
  raw.PutU32(1, 1);
  const uint8_t text[] = {'a', 'b'};
  raw.Put(3, text);
  auto b = AttrSet::Parse(raw.bytes(), kRules, "msg");
  ASSERT_FALSE(b.has_value());
  EXPECT_EQ(b.error().message, "msg: A_STRING: string without a terminating NUL");
}

TEST(AttrSetTest, RejectsANestWhoseChildrenOverrunIt) {
  AttrWriter w;
  w.PutU32(1, 1);
  const uint8_t bad_child[] = {40, 0, 1, 0, 0, 0, 0, 0};  // claims 40 bytes, has 8
  w.Put(4, bad_child);
  auto set = AttrSet::Parse(w.bytes(), kRules, "msg");
  ASSERT_FALSE(set.has_value());
  EXPECT_EQ(set.error().message,
            "msg: A_NEST: attribute 1 at offset 0 is truncated (length 40, 8 bytes left)");
}

TEST(SplitAttrsTest, RejectsTruncatedHeaderAndShortLength) {
  const uint8_t header_only[] = {8, 0, 1};
  auto a = SplitAttrs(header_only, "m");
  ASSERT_FALSE(a.has_value());
  EXPECT_EQ(a.error().message, "m: truncated attribute header at offset 0");
  const uint8_t short_len[] = {2, 0, 1, 0};
  auto b = SplitAttrs(short_len, "m");
  ASSERT_FALSE(b.has_value());
  EXPECT_EQ(b.error().message, "m: attribute 1 at offset 0 has length 2 (< 4)");
  const uint8_t padding[] = {4, 0, 6, 0, 0, 0};
  EXPECT_TRUE(SplitAttrs(padding, "m").has_value());
}

TEST(SplitAttrsTest, EveryTruncationOfAMessageIsSafeAndCutsInsideAnAttributeFail) {
  AttrWriter w;
  w.PutU32(1, 5);
  w.PutString(3, "abc");
  w.PutU8(5, 3);
  const Bytes& full = w.bytes();
  ASSERT_EQ(full.size(), 24u);
  for (size_t n = 0; n < full.size(); ++n) {
    auto parsed = AttrSet::Parse(ByteView(full).first(n), kRules, "m");
    // Whole attributes survive a cut at 8 (A_U32), 16 (+ A_STRING) and after the last one's
    // payload (21: its padding may be missing); a cut inside an attribute fails.
    EXPECT_EQ(parsed.has_value(), n == 8 || n == 16 || n >= 21) << "cut at " << n;
  }
}

TEST(NetlinkTest, RequestRoundTripsThroughTheDecoder) {
  AttrWriter w;
  w.PutU32(3, 77);
  const Bytes datagram = EncodeRequest(28, kNlmFAck, 9, 0, GenlMessage{131, w.bytes()});
  auto frames = DecodeDatagram(datagram);
  ASSERT_TRUE(frames.has_value());
  ASSERT_EQ(frames->size(), 1u);
  const NetlinkFrame& f = (*frames)[0];
  EXPECT_EQ(f.kind, NetlinkFrame::Kind::kData);
  EXPECT_EQ(f.type, 28);
  EXPECT_EQ(f.flags, kNlmFAck | kNlmFRequest);
  EXPECT_EQ(f.seq, 9u);
  EXPECT_EQ(f.message.cmd, 131);
  EXPECT_EQ(f.message.attrs, w.bytes());
}

TEST(NetlinkTest, DecodesErrorWithExtackTextAndAckWithCookie) {
  Bytes datagram = EncodeError(5, 1, -22, "invalid channel definition");
  const Bytes ack = EncodeError(6, 1, 0, "", 0x1122334455667788ull);
  datagram.insert(datagram.end(), ack.begin(), ack.end());
  auto frames = DecodeDatagram(datagram);
  ASSERT_TRUE(frames.has_value());
  ASSERT_EQ(frames->size(), 2u);
  EXPECT_EQ((*frames)[0].kind, NetlinkFrame::Kind::kError);
  EXPECT_EQ((*frames)[0].error, -22);
  EXPECT_EQ((*frames)[0].extack_msg, "invalid channel definition");
  EXPECT_EQ((*frames)[1].kind, NetlinkFrame::Kind::kAck);
  EXPECT_EQ((*frames)[1].seq, 6u);
  ASSERT_TRUE((*frames)[1].extack_cookie.has_value());
  EXPECT_EQ(*(*frames)[1].extack_cookie, 0x1122334455667788ull);
}

TEST(NetlinkTest, SkipsAnEchoedRequestWhenTheAckIsNotCapped) {
  // nlmsgerr with the whole 24-byte request echoed, then a MSG TLV.
  Bytes d = {0, 0, 0, 0, 2, 0, 0x00, 0x02, 5, 0, 0, 0, 1, 0, 0, 0};  // header, flags = ACK_TLVS
  const Bytes body = {0xea, 0xff, 0xff, 0xff,                        // -22
                      24,   0,    0,    0,    28,  0, 5, 0, 5, 0, 0, 0,
                      0,    0,    0,    0,    131, 1, 0, 0, 8, 0, 3, 0};
  d.insert(d.end(), body.begin(), body.end());
  AttrWriter tlv;
  tlv.PutString(1, "FTM: must specify preamble");
  d.insert(d.end(), tlv.bytes().begin(), tlv.bytes().end());
  d[0] = static_cast<uint8_t>(d.size());
  auto frames = DecodeDatagram(d);
  ASSERT_TRUE(frames.has_value()) << frames.error().ToString();
  ASSERT_EQ(frames->size(), 1u);
  EXPECT_EQ((*frames)[0].error, -22);
  EXPECT_EQ((*frames)[0].extack_msg, "FTM: must specify preamble");
}

TEST(NetlinkTest, RejectsLengthsThatLieAndShortBodies) {
  Bytes d = EncodeDone(3, 0, 0);
  d[0] = 200;
  auto a = DecodeDatagram(d);
  ASSERT_FALSE(a.has_value());
  EXPECT_EQ(a.error().message, "netlink message at offset 0 has length 200 (20 bytes left)");
  Bytes e = EncodeError(3, 0, -16);
  e.resize(24);
  e[0] = 24;
  auto b = DecodeDatagram(e);
  ASSERT_FALSE(b.has_value());
  EXPECT_EQ(b.error().message, "netlink error message too short (8 bytes)");
  Bytes g = EncodeData(28, 0, 0, 0, GenlMessage{34, {}});
  g.resize(18);
  g[0] = 18;
  auto c = DecodeDatagram(g);
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.error().message, "generic netlink message too short (2 bytes)");
}

TEST(NetlinkTest, DoneCarriesTheDumpError) {
  auto frames = DecodeDatagram(EncodeDone(4, 0, -95));
  ASSERT_TRUE(frames.has_value());
  ASSERT_EQ(frames->size(), 1u);
  EXPECT_EQ((*frames)[0].kind, NetlinkFrame::Kind::kDone);
  EXPECT_EQ((*frames)[0].error, -95);
}

}  // namespace
}  // namespace rttloc::nl80211
