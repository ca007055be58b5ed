#include "core/obstacle_index.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rttloc::core {
namespace {

bool BoxesOverlap(const Eigen::Vector2d& a_min, const Eigen::Vector2d& a_max,
                  const Eigen::Vector2d& b_min, const Eigen::Vector2d& b_max) {
  return a_min.x() <= b_max.x() && b_min.x() <= a_max.x() && a_min.y() <= b_max.y() &&
         b_min.y() <= a_max.y();
}

}  // namespace

ObstacleIndex::ObstacleIndex(const Site& site, int level) {
  for (const Obstacle& obstacle : site.obstacles) {
    if (obstacle.level != level || obstacle.polygon.size() < 3) continue;
    Polygon polygon;
    polygon.points = obstacle.polygon;
    polygon.min = polygon.max = obstacle.polygon.front();
    for (const auto& p : obstacle.polygon) {
      polygon.min = polygon.min.cwiseMin(p);
      polygon.max = polygon.max.cwiseMax(p);
    }
    int kind = KindIndex(obstacle.kind);
    if (kind < 0) {
      kind = static_cast<int>(kinds_.size());
      kinds_.push_back(obstacle.kind);
    }
    polygon.kind = kind;
    polygons_.push_back(std::move(polygon));
  }
  for (const Wall& wall : site.walls) {
    if (wall.level == level) walls_.emplace_back(wall.from, wall.to);
  }
}

int ObstacleIndex::KindIndex(const std::string& kind) const {
  for (size_t i = 0; i < kinds_.size(); ++i) {
    if (kinds_[i] == kind) return static_cast<int>(i);
  }
  return -1;
}

bool ObstacleIndex::InsideObstacle(const Eigen::Vector2d& point) const {
  for (const Polygon& polygon : polygons_) {
    if (point.x() < polygon.min.x() || point.x() > polygon.max.x() || point.y() < polygon.min.y() ||
        point.y() > polygon.max.y()) {
      continue;
    }
    if (PointInPolygon(point, polygon.points)) return true;
  }
  return false;
}

double ObstacleIndex::ClearanceM(const Eigen::Vector2d& point) const {
  double best = std::numeric_limits<double>::infinity();
  for (const Polygon& polygon : polygons_) {
    const size_t n = polygon.points.size();
    for (size_t i = 0, j = n - 1; i < n; j = i++) {
      best = std::min(best, DistanceToSegment(point, polygon.points[j], polygon.points[i]));
    }
  }
  for (const auto& [from, to] : walls_) best = std::min(best, DistanceToSegment(point, from, to));
  return best;
}

Crossings ObstacleIndex::Cross(const Eigen::Vector2d& from, const Eigen::Vector2d& to) const {
  Crossings crossings;
  crossings.obstacle_edges.assign(kinds_.size(), 0);
  const Eigen::Vector2d box_min = from.cwiseMin(to);
  const Eigen::Vector2d box_max = from.cwiseMax(to);
  for (const Polygon& polygon : polygons_) {
    if (!BoxesOverlap(box_min, box_max, polygon.min, polygon.max)) continue;
    const size_t n = polygon.points.size();
    int edges = 0;
    for (size_t i = 0, j = n - 1; i < n; j = i++) {
      if (SegmentsCross(from, to, polygon.points[j], polygon.points[i])) ++edges;
    }
    crossings.obstacle_edges[polygon.kind] += edges;
  }
  for (const auto& [a, b] : walls_) {
    if (SegmentsCross(from, to, a, b)) ++crossings.wall_segments;
  }
  return crossings;
}

bool ObstacleIndex::PathBlocked(const Eigen::Vector2d& from, const Eigen::Vector2d& to) const {
  if (InsideObstacle(from) || InsideObstacle(to)) return true;
  const Crossings crossings = Cross(from, to);
  if (crossings.wall_segments > 0) return true;
  for (int edges : crossings.obstacle_edges) {
    if (edges > 0) return true;
  }
  return false;
}

}  // namespace rttloc::core
