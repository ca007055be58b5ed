// A map of one level as an SVG document, after Horn 2022 Figure 7 (and Figure 8's colours): the
// floor, shelves (beige polygons) and walls, the posterior as a blue-to-red heat map, APs as
// squares (green: responding to ranging; magenta: ranged but silent; yellow: known from scans but
// not selected), the estimate with its 68% circle, the truth, a legend, a scale bar and a title.
#ifndef RTTLOC_CORE_SVG_MAP_H_
#define RTTLOC_CORE_SVG_MAP_H_

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/ap_table.h"
#include "core/site.h"

namespace rttloc::core {

enum class ApMarkerState { kResponding, kRangedSilent, kKnownNotSelected };  // Fig. 7/8 colours

struct ApMarker {
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  std::string label;
  ApMarkerState state = ApMarkerState::kKnownNotSelected;
};

struct Heatmap {                                       // a posterior on a regular grid of one level
  Eigen::Vector2d origin_m = Eigen::Vector2d::Zero();  // min corner of cell (0, 0)
  double cell_m = 0.5;
  int nx = 0, ny = 0;
  std::vector<float> values;  // row-major, index iy * nx + ix, any non-negative scale
};

struct MapPicture {
  const Site* site = nullptr;
  int level = 0;
  std::string title;
  std::optional<Heatmap> heatmap;
  std::optional<Eigen::Vector2d> estimate_m;
  double accuracy_m = 0;  // radius of the estimate's 68% circle; 0 draws none
  std::optional<Eigen::Vector2d> truth_m;
  std::vector<ApMarker> aps;
};

// The site's APs on `level`, all in one state, labelled with their ids.
std::vector<ApMarker> SiteApMarkers(const Site& site, int level, ApMarkerState state);

// Fill colours of the AP states, as written in the SVG ("#00c000", "#ff00ff", "#ffd800").
std::string_view ApMarkerColour(ApMarkerState state);

// Text with & < > " ' escaped and XML-invalid control characters dropped.
std::string XmlEscape(std::string_view text);

// Markers for the site's APs on `level`, coloured as in Fig. 7 from the best state of their
// BSSIDs (responding > not-responding > candidate), keyed by AP id; APs with no entry, or only
// unusable BSSIDs, are drawn as known but not selected.
std::vector<ApMarker> ApMarkersFromStates(const Site& site, int level,
                                          const std::map<std::string, ApState>& best_state);
// Folds one BSSID's state into the best state of its AP.
void MergeApState(std::map<std::string, ApState>& best_state, const std::string& ap_id,
                  ApState state);

// A standalone SVG document (UTF-8). The drawing spans the site's bounds (or, without a site, what
// is drawn). The heat map is drawn where a cell exceeds 1% of the maximum; grids of more than
// 40 000 cells are reduced by taking the maximum over square blocks, and equal-coloured runs in a
// row merge into one rectangle, so any grid gives at most a few MB. Elements with non-finite
// coordinates, and a heat map whose size does not match nx * ny, are left out.
std::string RenderSvg(const MapPicture& picture);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SVG_MAP_H_
