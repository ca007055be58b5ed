#include "core/svg_map.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <sstream>

namespace rttloc::core {
namespace {

constexpr double kMapSizePx = 1000.0;  // the longer side of the drawn area
constexpr double kMarginPx = 20.0;
constexpr double kTitlePx = 44.0;
constexpr double kLegendPx = 78.0;
constexpr double kMinWidthPx = 820.0;  // room for the legend
constexpr double kApSquarePx = 10.0;
constexpr size_t kMaxHeatBlocks = 40000;
constexpr double kHeatThreshold = 0.01;  // of the maximum
constexpr int kHeatLevels = 32;          // colour steps; equal neighbours merge

constexpr const char* kFloorFill = "#f2f2f2";
constexpr const char* kObstacleFill = "#e8d6a8";  // the paper's beige shelves
constexpr const char* kObstacleStroke = "#b09a68";
constexpr const char* kWallStroke = "#3a3a3a";
constexpr const char* kEstimateColour = "#000000";
constexpr const char* kTruthColour = "#0078ff";

// Fixed-point pixel numbers; never NaN in the output.
std::string Px(double value) {
  if (!std::isfinite(value)) value = 0.0;
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%.2f", value);
  return buffer;
}

// Blue (0) through cyan, green and yellow to red (1): hue 240 -> 0 degrees at full value.
std::string RampColour(double t) {
  t = std::clamp(t, 0.0, 1.0);
  const double h = (1.0 - t) * 4.0;  // sextants 0 (red) .. 4 (blue)
  const int sextant = std::min(static_cast<int>(h), 3);
  const double f = h - sextant;
  double r = 0, g = 0, b = 0;
  switch (sextant) {
    case 0:
      r = 1;
      g = f;
      break;  // red -> yellow
    case 1:
      r = 1 - f;
      g = 1;
      break;  // yellow -> green
    case 2:
      g = 1;
      b = f;
      break;  // green -> cyan
    default:
      g = 1 - f;
      b = 1;
      break;  // cyan -> blue
  }
  char buffer[8];
  std::snprintf(buffer, sizeof buffer, "#%02x%02x%02x", static_cast<int>(std::lround(r * 255)),
                static_cast<int>(std::lround(g * 255)), static_cast<int>(std::lround(b * 255)));
  return buffer;
}

// Site metres to SVG pixels: x right, y flipped so that the site's y points up.
struct Frame {
  Eigen::Vector2d min_m, max_m;
  double px_per_m = 1.0;
  double left_px = kMarginPx, top_px = kTitlePx;

  double X(double x_m) const { return left_px + (x_m - min_m.x()) * px_per_m; }
  double Y(double y_m) const { return top_px + (max_m.y() - y_m) * px_per_m; }
  double MapWidthPx() const { return (max_m.x() - min_m.x()) * px_per_m; }
  double MapHeightPx() const { return (max_m.y() - min_m.y()) * px_per_m; }
};

bool ValidBounds(const Eigen::Vector2d& min_m, const Eigen::Vector2d& max_m) {
  return min_m.allFinite() && max_m.allFinite() && (max_m.array() > min_m.array()).all();
}

std::optional<std::string> HeatmapProblem(const Heatmap& heatmap) {
  if (heatmap.nx <= 0 || heatmap.ny <= 0) return "nx and ny must be positive";
  if (!std::isfinite(heatmap.cell_m) || heatmap.cell_m <= 0.0) return "cell_m must be positive";
  if (!heatmap.origin_m.allFinite()) return "origin is not finite";
  const uint64_t cells = static_cast<uint64_t>(heatmap.nx) * static_cast<uint64_t>(heatmap.ny);
  if (heatmap.values.size() != cells) return "values do not hold nx * ny cells";
  return std::nullopt;
}

Frame MakeFrame(const MapPicture& picture) {
  Frame frame;
  if (picture.site != nullptr && ValidBounds(picture.site->bounds_min, picture.site->bounds_max)) {
    frame.min_m = picture.site->bounds_min;
    frame.max_m = picture.site->bounds_max;
  } else {
    // No usable site: span whatever is drawn, with a margin, or 10 m around the origin.
    bool any = false;
    Eigen::Vector2d lo = Eigen::Vector2d::Zero(), hi = Eigen::Vector2d::Zero();
    auto include = [&](const Eigen::Vector2d& p) {
      if (!p.allFinite()) return;
      lo = any ? lo.cwiseMin(p) : p;
      hi = any ? hi.cwiseMax(p) : p;
      any = true;
    };
    if (picture.heatmap && !HeatmapProblem(*picture.heatmap)) {
      const Heatmap& h = *picture.heatmap;
      include(h.origin_m);
      include(h.origin_m +
              h.cell_m * Eigen::Vector2d(static_cast<double>(h.nx), static_cast<double>(h.ny)));
    }
    for (const ApMarker& ap : picture.aps) include(ap.position_m);
    if (picture.estimate_m) include(*picture.estimate_m);
    if (picture.truth_m) include(*picture.truth_m);
    if (!any) {
      lo = Eigen::Vector2d::Zero();
      hi = Eigen::Vector2d::Constant(10.0);
    }
    frame.min_m = lo.array() - 2.0;
    frame.max_m = hi.array() + 2.0;
  }
  const Eigen::Vector2d size_m = frame.max_m - frame.min_m;
  frame.px_per_m = kMapSizePx / std::max(size_m.x(), size_m.y());
  return frame;
}

void DrawHeatmap(std::ostream& out, const Frame& frame, const Heatmap& heatmap) {
  const size_t nx = static_cast<size_t>(heatmap.nx), ny = static_cast<size_t>(heatmap.ny);
  size_t block = 1;
  while ((nx + block - 1) / block * ((ny + block - 1) / block) > kMaxHeatBlocks) ++block;
  const size_t bx = (nx + block - 1) / block, by = (ny + block - 1) / block;
  std::vector<float> blocks(bx * by, 0.0f);
  for (size_t iy = 0; iy < ny; ++iy) {
    for (size_t ix = 0; ix < nx; ++ix) {
      const float v = heatmap.values[iy * nx + ix];
      if (!(v > 0.0f) || !std::isfinite(v)) continue;  // negative and NaN read as 0
      float& b = blocks[(iy / block) * bx + ix / block];
      b = std::max(b, v);
    }
  }
  const float peak = *std::max_element(blocks.begin(), blocks.end());
  if (!(peak > 0.0f)) return;

  out << "<g id=\"heatmap\" fill-opacity=\"0.75\" shape-rendering=\"crispEdges\">\n";
  auto level_of = [&](size_t i) {
    const double t = blocks[i] / peak;
    if (t <= kHeatThreshold) return -1;
    return std::min(kHeatLevels - 1, static_cast<int>(t * kHeatLevels));
  };
  const double block_m = heatmap.cell_m * static_cast<double>(block);
  for (size_t jy = 0; jy < by; ++jy) {
    const double y0_m = heatmap.origin_m.y() + block_m * static_cast<double>(jy);
    const double y1_m =
        heatmap.origin_m.y() + heatmap.cell_m * static_cast<double>(std::min((jy + 1) * block, ny));
    size_t jx = 0;
    while (jx < bx) {
      const int level = level_of(jy * bx + jx);
      size_t end = jx + 1;
      while (end < bx && level_of(jy * bx + end) == level) ++end;
      if (level >= 0) {
        const double x0_m = heatmap.origin_m.x() + block_m * static_cast<double>(jx);
        const double x1_m =
            heatmap.origin_m.x() + heatmap.cell_m * static_cast<double>(std::min(end * block, nx));
        out << "<rect x=\"" << Px(frame.X(x0_m)) << "\" y=\"" << Px(frame.Y(y1_m)) << "\" width=\""
            << Px((x1_m - x0_m) * frame.px_per_m) << "\" height=\""
            << Px((y1_m - y0_m) * frame.px_per_m) << "\" fill=\""
            << RampColour(static_cast<double>(level) / (kHeatLevels - 1)) << "\"/>\n";
      }
      jx = end;
    }
  }
  out << "</g>\n";
}

void DrawSite(std::ostream& out, const Frame& frame, const Site& site, int level) {
  out << "<g id=\"obstacles\" fill=\"" << kObstacleFill << "\" stroke=\"" << kObstacleStroke
      << "\" stroke-width=\"1\">\n";
  for (const Obstacle& obstacle : site.obstacles) {
    if (obstacle.level != level || obstacle.polygon.size() < 3) continue;
    const bool finite = std::all_of(obstacle.polygon.begin(), obstacle.polygon.end(),
                                    [](const Eigen::Vector2d& p) { return p.allFinite(); });
    if (!finite) continue;
    out << "<polygon points=\"";
    for (size_t i = 0; i < obstacle.polygon.size(); ++i) {
      out << (i ? " " : "") << Px(frame.X(obstacle.polygon[i].x())) << ","
          << Px(frame.Y(obstacle.polygon[i].y()));
    }
    out << "\"><title>" << XmlEscape(obstacle.kind) << "</title></polygon>\n";
  }
  out << "</g>\n";
  out << "<g id=\"walls\" stroke=\"" << kWallStroke << "\" stroke-width=\"2.5\""
      << " stroke-linecap=\"round\">\n";
  for (const Wall& wall : site.walls) {
    if (wall.level != level || !wall.from.allFinite() || !wall.to.allFinite()) continue;
    out << "<line x1=\"" << Px(frame.X(wall.from.x())) << "\" y1=\"" << Px(frame.Y(wall.from.y()))
        << "\" x2=\"" << Px(frame.X(wall.to.x())) << "\" y2=\"" << Px(frame.Y(wall.to.y()))
        << "\"/>\n";
  }
  out << "</g>\n";
}

void DrawApSquare(std::ostream& out, double cx_px, double cy_px, ApMarkerState state) {
  out << "<rect x=\"" << Px(cx_px - kApSquarePx / 2) << "\" y=\"" << Px(cy_px - kApSquarePx / 2)
      << "\" width=\"" << Px(kApSquarePx) << "\" height=\"" << Px(kApSquarePx) << "\" fill=\""
      << ApMarkerColour(state) << "\" stroke=\"#000000\" stroke-width=\"1\"/>\n";
}

void DrawTruthMarker(std::ostream& out, double cx_px, double cy_px) {
  const double r = 7.0;
  out << "<path d=\"M " << Px(cx_px - r) << " " << Px(cy_px - r) << " L " << Px(cx_px + r) << " "
      << Px(cy_px + r) << " M " << Px(cx_px - r) << " " << Px(cy_px + r) << " L " << Px(cx_px + r)
      << " " << Px(cy_px - r) << "\" stroke=\"" << kTruthColour
      << "\" stroke-width=\"3\" fill=\"none\"/>\n";
}

void DrawEstimateDot(std::ostream& out, double cx_px, double cy_px) {
  out << "<circle cx=\"" << Px(cx_px) << "\" cy=\"" << Px(cy_px) << "\" r=\"5\" fill=\""
      << kEstimateColour << "\" stroke=\"#ffffff\" stroke-width=\"1.5\"/>\n";
}

// 1, 2 or 5 times a power of ten, at most `target_m`.
double NiceLength(double target_m) {
  const double power = std::pow(10.0, std::floor(std::log10(target_m)));
  for (double mantissa : {5.0, 2.0, 1.0}) {
    if (mantissa * power <= target_m) return mantissa * power;
  }
  return power;
}

std::string LengthLabel(double length_m) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g m", length_m);
  return buffer;
}

void DrawLegend(std::ostream& out, const Frame& frame, double top_px) {
  out << "<g id=\"legend\" font-family=\"sans-serif\" font-size=\"12\" fill=\"#000000\">\n";
  double x = kMarginPx;
  const double row1 = top_px + 18;
  const std::array<std::pair<ApMarkerState, const char*>, 3> states = {{
      {ApMarkerState::kResponding, "AP responding"},
      {ApMarkerState::kRangedSilent, "AP ranged, silent"},
      {ApMarkerState::kKnownNotSelected, "AP known, not selected"},
  }};
  for (const auto& [state, text] : states) {
    DrawApSquare(out, x + 5, row1 - 4, state);
    out << "<text x=\"" << Px(x + 14) << "\" y=\"" << Px(row1) << "\">" << text << "</text>\n";
    x += 40 + 7.0 * std::char_traits<char>::length(text);
  }
  DrawEstimateDot(out, x + 5, row1 - 4);
  out << "<text x=\"" << Px(x + 14) << "\" y=\"" << Px(row1) << "\">estimate (68% circle)</text>\n";
  x += 175;
  DrawTruthMarker(out, x + 5, row1 - 4);
  out << "<text x=\"" << Px(x + 16) << "\" y=\"" << Px(row1) << "\">truth</text>\n";

  // Second row: the heat ramp and the scale bar.
  const double row2 = top_px + 48;
  out << "<text x=\"" << Px(kMarginPx) << "\" y=\"" << Px(row2) << "\">posterior: low</text>\n";
  const double ramp_x = kMarginPx + 98;
  out << "<rect x=\"" << Px(ramp_x) << "\" y=\"" << Px(row2 - 11) << "\" width=\"120\""
      << " height=\"12\" fill=\"url(#heat-ramp)\" stroke=\"#000000\" stroke-width=\"0.5\"/>\n";
  out << "<text x=\"" << Px(ramp_x + 126) << "\" y=\"" << Px(row2) << "\">high</text>\n";

  const double length_m = NiceLength((frame.max_m.x() - frame.min_m.x()) / 5.0);
  const double bar_px = length_m * frame.px_per_m;
  const double bar_x = ramp_x + 200;
  out << "<g id=\"scale-bar\" stroke=\"#000000\" stroke-width=\"2\">\n"
      << "<line x1=\"" << Px(bar_x) << "\" y1=\"" << Px(row2 - 4) << "\" x2=\""
      << Px(bar_x + bar_px) << "\" y2=\"" << Px(row2 - 4) << "\"/>\n"
      << "<line x1=\"" << Px(bar_x) << "\" y1=\"" << Px(row2 - 10) << "\" x2=\"" << Px(bar_x)
      << "\" y2=\"" << Px(row2 + 2) << "\"/>\n"
      << "<line x1=\"" << Px(bar_x + bar_px) << "\" y1=\"" << Px(row2 - 10) << "\" x2=\""
      << Px(bar_x + bar_px) << "\" y2=\"" << Px(row2 + 2) << "\"/>\n"
      << "</g>\n";
  out << "<text x=\"" << Px(bar_x + bar_px + 8) << "\" y=\"" << Px(row2) << "\">"
      << LengthLabel(length_m) << "</text>\n";
  out << "</g>\n";
}

}  // namespace

std::vector<ApMarker> SiteApMarkers(const Site& site, int level, ApMarkerState state) {
  std::vector<ApMarker> markers;
  for (const SiteAp& ap : site.aps) {
    if (ap.level == level) markers.push_back({ap.position.head<2>(), ap.id, state});
  }
  return markers;
}

std::string_view ApMarkerColour(ApMarkerState state) {
  switch (state) {
    case ApMarkerState::kResponding:
      return "#00c000";
    case ApMarkerState::kRangedSilent:
      return "#ff00ff";
    case ApMarkerState::kKnownNotSelected:
      return "#ffd800";
  }
  return "#ffd800";
}

std::string XmlEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        // XML 1.0 allows no control characters but tab, newline and carriage return.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' && c != '\r') break;
        out += c;
    }
  }
  return out;
}

std::string RenderSvg(const MapPicture& picture) {
  const Frame frame = MakeFrame(picture);
  const double width_px = std::max(2 * kMarginPx + frame.MapWidthPx(), kMinWidthPx);
  const double legend_top_px = frame.top_px + frame.MapHeightPx() + 8;
  const double height_px = legend_top_px + kLegendPx;

  std::ostringstream out;
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" << Px(width_px)
      << "\" height=\"" << Px(height_px) << "\" viewBox=\"0 0 " << Px(width_px) << " "
      << Px(height_px) << "\">\n";
  out << "<title>" << XmlEscape(picture.title) << "</title>\n";
  out << "<defs>\n<linearGradient id=\"heat-ramp\" x1=\"0\" y1=\"0\" x2=\"1\" y2=\"0\">\n";
  for (int i = 0; i <= 4; ++i) {
    out << "<stop offset=\"" << Px(i / 4.0) << "\" stop-color=\"" << RampColour(i / 4.0)
        << "\"/>\n";
  }
  out << "</linearGradient>\n</defs>\n";
  out << "<rect id=\"background\" x=\"0\" y=\"0\" width=\"" << Px(width_px) << "\" height=\""
      << Px(height_px) << "\" fill=\"#ffffff\"/>\n";

  std::string level_text = "level " + std::to_string(picture.level);
  if (picture.site != nullptr) {
    if (const Floor* floor = picture.site->FindFloor(picture.level);
        floor != nullptr && !floor->name.empty()) {
      level_text += " (" + floor->name + ")";
    }
  }
  // The level follows the title on its line, so a long title cannot run over it.
  out << "<text id=\"title\" x=\"" << Px(kMarginPx) << "\" y=\"28\" font-family=\"sans-serif\""
      << " font-size=\"18\" font-weight=\"bold\">" << XmlEscape(picture.title)
      << "<tspan font-size=\"13\" font-weight=\"normal\" dx=\"12\">" << XmlEscape(level_text)
      << "</tspan></text>\n";

  out << "<rect id=\"floor\" x=\"" << Px(frame.X(frame.min_m.x())) << "\" y=\""
      << Px(frame.Y(frame.max_m.y())) << "\" width=\"" << Px(frame.MapWidthPx()) << "\" height=\""
      << Px(frame.MapHeightPx()) << "\" fill=\"" << kFloorFill
      << "\" stroke=\"#808080\" stroke-width=\"1\"/>\n";

  if (picture.heatmap.has_value()) {
    if (const auto problem = HeatmapProblem(*picture.heatmap)) {
      out << "<!-- heat map left out: " << XmlEscape(*problem) << " -->\n";
    } else {
      DrawHeatmap(out, frame, *picture.heatmap);
    }
  }
  if (picture.site != nullptr) DrawSite(out, frame, *picture.site, picture.level);

  out << "<g id=\"aps\" font-family=\"sans-serif\" font-size=\"11\">\n";
  for (const ApMarker& ap : picture.aps) {
    if (!ap.position_m.allFinite()) continue;
    const double x = frame.X(ap.position_m.x()), y = frame.Y(ap.position_m.y());
    DrawApSquare(out, x, y, ap.state);
    if (!ap.label.empty()) {
      out << "<text x=\"" << Px(x + 8) << "\" y=\"" << Px(y - 7) << "\">" << XmlEscape(ap.label)
          << "</text>\n";
    }
  }
  out << "</g>\n";

  if (picture.truth_m.has_value() && picture.truth_m->allFinite()) {
    out << "<g id=\"truth\">\n";
    DrawTruthMarker(out, frame.X(picture.truth_m->x()), frame.Y(picture.truth_m->y()));
    out << "</g>\n";
  }
  if (picture.estimate_m.has_value() && picture.estimate_m->allFinite()) {
    const double x = frame.X(picture.estimate_m->x()), y = frame.Y(picture.estimate_m->y());
    out << "<g id=\"estimate\">\n";
    if (std::isfinite(picture.accuracy_m) && picture.accuracy_m > 0.0) {
      out << "<circle cx=\"" << Px(x) << "\" cy=\"" << Px(y) << "\" r=\""
          << Px(picture.accuracy_m * frame.px_per_m) << "\" fill=\"" << kEstimateColour
          << "\" fill-opacity=\"0.12\" stroke=\"" << kEstimateColour
          << "\" stroke-width=\"1.5\" stroke-dasharray=\"5 3\"/>\n";
    }
    DrawEstimateDot(out, x, y);
    out << "</g>\n";
  }

  DrawLegend(out, frame, legend_top_px);
  out << "</svg>\n";
  return out.str();
}

namespace {

int StateRank(ApState state) {  // lower is better
  switch (state) {
    case ApState::kResponding:
      return 0;
    case ApState::kNotResponding:
      return 1;
    case ApState::kCandidate:
      return 2;
    case ApState::kUnusable:
      return 3;
  }
  return 3;
}

}  // namespace

void MergeApState(std::map<std::string, ApState>& best_state, const std::string& ap_id,
                  ApState state) {
  auto [it, inserted] = best_state.emplace(ap_id, state);
  if (!inserted && StateRank(state) < StateRank(it->second)) it->second = state;
}

std::vector<ApMarker> ApMarkersFromStates(const Site& site, int level,
                                          const std::map<std::string, ApState>& best_state) {
  std::vector<ApMarker> markers;
  for (const SiteAp& ap : site.aps) {
    if (ap.level != level) continue;
    ApMarkerState marker = ApMarkerState::kKnownNotSelected;
    if (auto it = best_state.find(ap.id); it != best_state.end()) {
      if (it->second == ApState::kResponding) marker = ApMarkerState::kResponding;
      if (it->second == ApState::kNotResponding) marker = ApMarkerState::kRangedSilent;
    }
    markers.push_back({ap.position.head<2>(), ap.id, marker});
  }
  return markers;
}

}  // namespace rttloc::core
