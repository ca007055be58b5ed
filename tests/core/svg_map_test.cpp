#include "core/svg_map.h"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace rttloc::core {
namespace {

// A small XML well-formedness check: balanced tags, quoted attributes, entities only from the
// predefined five or numeric, no raw '<' in text, and no NaN/inf in attribute values. Counts
// elements by name.
struct XmlCheck {
  bool ok = true;
  std::string problem;
  std::map<std::string, int> elements;
  std::vector<std::string> attribute_values;
  std::string text;  // all character data, entities left as written
};

bool EntitiesOk(const std::string& s) {
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '&') continue;
    const size_t end = s.find(';', i);
    if (end == std::string::npos) return false;
    const std::string name = s.substr(i + 1, end - i - 1);
    if (name != "amp" && name != "lt" && name != "gt" && name != "quot" && name != "apos" &&
        (name.empty() || name[0] != '#')) {
      return false;
    }
  }
  return true;
}

XmlCheck CheckXml(const std::string& doc) {
  XmlCheck check;
  auto fail = [&](const std::string& why) {
    if (check.ok) check.problem = why;
    check.ok = false;
  };
  std::vector<std::string> stack;
  size_t i = 0;
  bool seen_root = false;
  while (i < doc.size() && check.ok) {
    if (doc[i] != '<') {
      const size_t next = doc.find('<', i);
      const std::string text = doc.substr(i, next - i);
      if (text.find('>') != std::string::npos) fail("raw '>' in text");
      if (!EntitiesOk(text)) fail("bad entity in text: " + text);
      if (stack.empty() && text.find_first_not_of(" \n\r\t") != std::string::npos) {
        fail("text outside the root");
      }
      check.text += text;
      i = next == std::string::npos ? doc.size() : next;
      continue;
    }
    if (doc.compare(i, 4, "<!--") == 0) {
      const size_t end = doc.find("-->", i);
      if (end == std::string::npos) fail("unclosed comment");
      i = end + 3;
      continue;
    }
    if (doc.compare(i, 2, "<?") == 0) {
      const size_t end = doc.find("?>", i);
      if (end == std::string::npos || i != 0) fail("misplaced declaration");
      i = end + 2;
      continue;
    }
    // A tag: scan to its '>' outside quotes.
    size_t j = i + 1;
    char quote = 0;
    while (j < doc.size() && (quote != 0 || doc[j] != '>')) {
      if (quote == 0 && (doc[j] == '"' || doc[j] == '\'')) {
        quote = doc[j];
      } else if (quote != 0 && doc[j] == quote) {
        quote = 0;
      } else if (doc[j] == '<') {
        fail("'<' inside a tag");
      }
      ++j;
    }
    if (j >= doc.size()) {
      fail("unterminated tag");
      break;
    }
    std::string tag = doc.substr(i + 1, j - i - 1);
    i = j + 1;
    if (!tag.empty() && tag[0] == '/') {
      const std::string name = tag.substr(1);
      if (stack.empty() || stack.back() != name) fail("mismatched </" + name + ">");
      if (!stack.empty()) stack.pop_back();
      continue;
    }
    const bool self_closing = !tag.empty() && tag.back() == '/';
    if (self_closing) tag.pop_back();
    size_t k = 0;
    while (k < tag.size() && !std::isspace(static_cast<unsigned char>(tag[k]))) ++k;
    const std::string name = tag.substr(0, k);
    if (name.empty()) fail("empty tag name");
    if (stack.empty()) {
      if (seen_root) fail("second root element");
      seen_root = true;
    }
    ++check.elements[name];
    // Attributes: name="value" pairs.
    while (k < tag.size() && check.ok) {
      while (k < tag.size() && std::isspace(static_cast<unsigned char>(tag[k]))) ++k;
      if (k >= tag.size()) break;
      const size_t eq = tag.find('=', k);
      if (eq == std::string::npos || eq + 1 >= tag.size() || tag[eq + 1] != '"') {
        fail("attribute without a quoted value in <" + name + ">");
        break;
      }
      const size_t close = tag.find('"', eq + 2);
      if (close == std::string::npos) {
        fail("unterminated attribute");
        break;
      }
      const std::string value = tag.substr(eq + 2, close - eq - 2);
      if (!EntitiesOk(value)) fail("bad entity in attribute");
      check.attribute_values.push_back(value);
      k = close + 1;
    }
    if (!self_closing) stack.push_back(name);
  }
  if (!stack.empty()) fail("unclosed <" + stack.back() + ">");
  if (!seen_root) fail("no root element");
  for (const std::string& value : check.attribute_values) {
    std::string lower;
    for (char c : value) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (lower.find("nan") != std::string::npos || lower.find("inf") != std::string::npos) {
      fail("non-finite number in attribute: " + value);
    }
  }
  return check;
}

size_t Count(const std::string& haystack, const std::string& needle) {
  size_t n = 0;
  for (size_t at = haystack.find(needle); at != std::string::npos;
       at = haystack.find(needle, at + needle.size())) {
    ++n;
  }
  return n;
}

Site StoreSite() {
  Site site;
  site.name = "Box store";
  site.floors = {{0, 0.0, "Ground"}};
  site.bounds_min = Eigen::Vector2d(0.0, 0.0);
  site.bounds_max = Eigen::Vector2d(82.0, 107.0);
  site.obstacles = {{0, {{10, 10}, {12, 10}, {12, 40}, {10, 40}}, "shelf"},
                    {0, {{20, 10}, {22, 10}, {22, 40}, {20, 40}}, "shelf"},
                    {1, {{30, 10}, {32, 10}, {32, 40}}, "other level"}};
  site.walls = {{0, {0, 50}, {30, 50}}};
  return site;
}

Heatmap GaussianHeatmap(int nx, int ny, double cell_m, const Eigen::Vector2d& centre_m,
                        double sigma_m) {
  Heatmap heatmap;
  heatmap.cell_m = cell_m;
  heatmap.nx = nx;
  heatmap.ny = ny;
  heatmap.values.resize(static_cast<size_t>(nx) * ny);
  for (int iy = 0; iy < ny; ++iy) {
    for (int ix = 0; ix < nx; ++ix) {
      const Eigen::Vector2d c((ix + 0.5) * cell_m, (iy + 0.5) * cell_m);
      heatmap.values[static_cast<size_t>(iy) * nx + ix] =
          static_cast<float>(std::exp(-0.5 * (c - centre_m).squaredNorm() / (sigma_m * sigma_m)));
    }
  }
  return heatmap;
}

MapPicture FullPicture(const Site& site) {
  MapPicture picture;
  picture.site = &site;
  picture.title = "Box store, t = 12.5 s";
  picture.heatmap = GaussianHeatmap(164, 214, 0.5, {31.5, 12.0}, 2.0);
  picture.estimate_m = Eigen::Vector2d(31.0, 12.5);
  picture.accuracy_m = 2.4;
  picture.truth_m = Eigen::Vector2d(31.5, 12.0);
  picture.aps = {{{20, 30}, "ap-01", ApMarkerState::kResponding},
                 {{60, 80}, "ap-02", ApMarkerState::kRangedSilent},
                 {{5, 100}, "ap-03", ApMarkerState::kKnownNotSelected}};
  return picture;
}

TEST(SvgMapTest, FullPictureIsWellFormedAndHasEveryLayer) {
  const Site site = StoreSite();
  const std::string svg = RenderSvg(FullPicture(site));
  const XmlCheck check = CheckXml(svg);
  ASSERT_TRUE(check.ok) << check.problem;
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_EQ(check.elements.at("svg"), 1);
  EXPECT_NE(svg.find("xmlns=\"http://www.w3.org/2000/svg\""), std::string::npos);
  EXPECT_EQ(check.elements.at("polygon"), 2);  // the other level's obstacle is not drawn
  EXPECT_NE(svg.find("id=\"walls\""), std::string::npos);
  EXPECT_GE(check.elements.at("line"), 1 + 3);  // the wall and the scale bar
  EXPECT_NE(svg.find("id=\"heatmap\""), std::string::npos);
  EXPECT_NE(svg.find("id=\"legend\""), std::string::npos);
  EXPECT_NE(svg.find("id=\"scale-bar\""), std::string::npos);
  EXPECT_NE(svg.find("id=\"estimate\""), std::string::npos);
  EXPECT_NE(svg.find("id=\"truth\""), std::string::npos);
  EXPECT_NE(svg.find("stroke-dasharray"), std::string::npos);  // the accuracy circle
  EXPECT_NE(check.text.find("Box store, t = 12.5 s"), std::string::npos);
  EXPECT_NE(check.text.find("level 0 (Ground)"), std::string::npos);
  // 82 m wide: a 5 x 10^k bar at most a fifth of the width is 10 m.
  EXPECT_NE(check.text.find("10 m"), std::string::npos);
  for (const char* label : {"ap-01", "ap-02", "ap-03"}) {
    EXPECT_NE(check.text.find(label), std::string::npos) << label;
  }
  // Fig. 7 colours: each AP state once on the map and once in the legend; beige shelves.
  for (ApMarkerState state : {ApMarkerState::kResponding, ApMarkerState::kRangedSilent,
                              ApMarkerState::kKnownNotSelected}) {
    EXPECT_EQ(Count(svg, "fill=\"" + std::string(ApMarkerColour(state)) + "\""), 2u);
  }
  EXPECT_NE(svg.find("#e8d6a8"), std::string::npos);
  // The hot spot is red, its fringe blue.
  const size_t heat = svg.find("id=\"heatmap\"");
  const std::string group = svg.substr(heat, svg.find("</g>", heat) - heat);
  EXPECT_NE(group.find("fill=\"#ff0000\""), std::string::npos);
  EXPECT_NE(group.find("fill=\"#0000ff\""), std::string::npos);
}

TEST(SvgMapTest, YPointsUpInSiteCoordinates) {
  const Site site = StoreSite();
  MapPicture picture;
  picture.site = &site;
  picture.aps = {{{0.0, 0.0}, "low", ApMarkerState::kResponding},
                 {{0.0, 107.0}, "high", ApMarkerState::kRangedSilent}};
  const std::string svg = RenderSvg(picture);
  ASSERT_TRUE(CheckXml(svg).ok);
  auto y_of_label = [&](const std::string& label) {
    const size_t at = svg.find(">" + label + "</text>");
    const size_t tag = svg.rfind("<text", at);
    const size_t y = svg.find("y=\"", tag);
    return std::stod(svg.substr(y + 3));
  };
  EXPECT_GT(y_of_label("low"), y_of_label("high") + 500.0);
}

TEST(SvgMapTest, LabelsAndTitleAreEscaped) {
  const Site site = StoreSite();
  MapPicture picture;
  picture.site = &site;
  picture.title = "A&B <store> \"x\" 'y'";
  picture.aps = {{{20, 30}, "<ap&1>", ApMarkerState::kResponding}};
  const std::string svg = RenderSvg(picture);
  const XmlCheck check = CheckXml(svg);
  ASSERT_TRUE(check.ok) << check.problem;
  EXPECT_NE(svg.find("&lt;ap&amp;1&gt;"), std::string::npos);
  EXPECT_NE(svg.find("A&amp;B &lt;store&gt; &quot;x&quot; &apos;y&apos;"), std::string::npos);
  EXPECT_EQ(svg.find("<ap&1>"), std::string::npos);
  EXPECT_EQ(XmlEscape(std::string("a\x01") + "b\tc"), "ab\tc");
}

TEST(SvgMapTest, LargeHeatmapStaysSmall) {
  Site site = StoreSite();
  site.bounds_max = Eigen::Vector2d(1000.0, 1000.0);
  MapPicture picture;
  picture.site = &site;
  // 2000 x 2000 cells of 0.5 m with a wide blob: most cells are above 1% of the peak.
  picture.heatmap = GaussianHeatmap(2000, 2000, 0.5, {500.0, 500.0}, 200.0);
  const std::string svg = RenderSvg(picture);
  const XmlCheck check = CheckXml(svg);
  ASSERT_TRUE(check.ok) << check.problem;
  EXPECT_LT(svg.size(), 3u * 1024 * 1024);
  EXPECT_GT(check.elements.at("rect"), 100);
  EXPECT_LE(check.elements.at("rect"), 40000 + 20);

  // Worst case for run merging: every other cell hot.
  for (size_t i = 0; i < picture.heatmap->values.size(); ++i) {
    picture.heatmap->values[i] = (i % 2) ? 1.0f : 0.5f * static_cast<float>(i % 7) / 7.0f;
  }
  const std::string noisy = RenderSvg(picture);
  EXPECT_TRUE(CheckXml(noisy).ok);
  EXPECT_LT(noisy.size(), 4u * 1024 * 1024);
}

TEST(SvgMapTest, HeatmapDrawsOnlyCellsAboveOnePercentOfTheMaximum) {
  Site site = StoreSite();
  site.obstacles.clear();
  site.walls.clear();
  MapPicture picture;
  picture.site = &site;
  Heatmap heatmap;
  heatmap.origin_m = Eigen::Vector2d(10.0, 10.0);
  heatmap.cell_m = 1.0;
  heatmap.nx = 5;
  heatmap.ny = 1;
  // Cells: peak, 0.5%, negative, NaN, 2%: two cells drawn, neither adjacent nor equal in colour.
  heatmap.values = {100.0f, 0.5f, -3.0f, std::numeric_limits<float>::quiet_NaN(), 2.0f};
  picture.heatmap = heatmap;
  const std::string svg = RenderSvg(picture);
  ASSERT_TRUE(CheckXml(svg).ok);
  const size_t start = svg.find("id=\"heatmap\"");
  ASSERT_NE(start, std::string::npos);
  const std::string group = svg.substr(start, svg.find("</g>", start) - start);
  EXPECT_EQ(Count(group, "<rect"), 2u);
  EXPECT_NE(group.find("fill=\"#ff0000\""), std::string::npos);  // the peak is red
  EXPECT_NE(group.find("fill=\"#0000ff\""), std::string::npos);  // 2% is blue
}

TEST(SvgMapTest, BadHeatmapAndNonFiniteMarkersAreLeftOut) {
  const Site site = StoreSite();
  MapPicture picture = FullPicture(site);
  picture.heatmap->values.pop_back();  // size no longer nx * ny
  picture.estimate_m = Eigen::Vector2d(std::numeric_limits<double>::quiet_NaN(), 1.0);
  picture.truth_m = Eigen::Vector2d(1.0, std::numeric_limits<double>::infinity());
  picture.accuracy_m = std::numeric_limits<double>::quiet_NaN();
  picture.aps.push_back(
      {{std::numeric_limits<double>::quiet_NaN(), 0}, "bad", ApMarkerState::kResponding});
  const std::string svg = RenderSvg(picture);
  const XmlCheck check = CheckXml(svg);
  ASSERT_TRUE(check.ok) << check.problem;
  EXPECT_EQ(svg.find("id=\"heatmap\""), std::string::npos);
  EXPECT_NE(svg.find("heat map left out"), std::string::npos);
  EXPECT_EQ(svg.find("id=\"estimate\""), std::string::npos);
  EXPECT_EQ(svg.find("id=\"truth\""), std::string::npos);
  EXPECT_EQ(check.text.find("bad"), std::string::npos);
}

TEST(SvgMapTest, WithoutASiteTheDrawingSpansWhatIsDrawn) {
  MapPicture picture;
  picture.title = "no site";
  picture.aps = {{{100, 200}, "a", ApMarkerState::kResponding},
                 {{140, 230}, "b", ApMarkerState::kResponding}};
  const std::string svg = RenderSvg(picture);
  const XmlCheck check = CheckXml(svg);
  ASSERT_TRUE(check.ok) << check.problem;
  EXPECT_EQ(check.elements.count("polygon"), 0u);
  EXPECT_NE(check.text.find("level 0"), std::string::npos);

  const std::string empty = RenderSvg(MapPicture{});
  EXPECT_TRUE(CheckXml(empty).ok) << CheckXml(empty).problem;
}

TEST(SvgMapTest, SiteApMarkersTakeTheLevelsApsAndIds) {
  Site site = StoreSite();
  site.floors.push_back({1, 4.0, "Upper"});
  site.aps = {{"ap-01", {20, 30, 6.5}, 0, {}}, {"ap-02", {40, 30, 3.0}, 1, {}}};
  const auto markers = SiteApMarkers(site, 0, ApMarkerState::kKnownNotSelected);
  ASSERT_EQ(markers.size(), 1u);
  EXPECT_EQ(markers[0].label, "ap-01");
  EXPECT_EQ(markers[0].position_m, Eigen::Vector2d(20, 30));
  EXPECT_EQ(markers[0].state, ApMarkerState::kKnownNotSelected);
}

TEST(XmlCheckTest, TheCheckerRejectsBrokenDocuments) {
  EXPECT_TRUE(CheckXml("<svg><g></g></svg>").ok);
  EXPECT_FALSE(CheckXml("<svg><g></svg>").ok);
  EXPECT_FALSE(CheckXml("<svg><text>a & b</text></svg>").ok);
  EXPECT_FALSE(CheckXml("<svg x=\"nan\"></svg>").ok);
  EXPECT_FALSE(CheckXml("<svg></svg><svg></svg>").ok);
  EXPECT_FALSE(CheckXml("<svg><text>a > b</text></svg>").ok);
}

}  // namespace
}  // namespace rttloc::core
