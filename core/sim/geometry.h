// Plane geometry the simulator needs: point in polygon, segment crossings, and a site's obstacles
// prepared for fast "is this point free" and "how many walls does this path cross" queries.
#ifndef RTTLOC_CORE_SIM_GEOMETRY_H_
#define RTTLOC_CORE_SIM_GEOMETRY_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/site.h"

namespace rttloc::core {

// Even-odd rule; points exactly on an edge may fall either way.
bool PointInPolygon(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& point);
// True when segment ab crosses cd at a point interior to ab; on cd the interval is half-open
// [c, d), so a path through a polygon's vertex crosses exactly one of the two edges that meet
// there.
bool SegmentsCross(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                   const Eigen::Vector2d& d);
double DistanceToSegment(const Eigen::Vector2d& point, const Eigen::Vector2d& a,
                         const Eigen::Vector2d& b);

// Edges crossed by a straight path, by what they belong to.
struct Crossings {
  std::vector<int> obstacle_edges;  // per obstacle kind index (ObstacleIndex::kinds())
  int wall_segments = 0;
};

// One level's obstacles and walls with bounding boxes.
class ObstacleIndex {
 public:
  ObstacleIndex() = default;
  ObstacleIndex(const Site& site, int level);

  bool InsideObstacle(const Eigen::Vector2d& point) const;
  // Distance from `point` to the nearest obstacle edge or wall (infinity when there are none).
  double ClearanceM(const Eigen::Vector2d& point) const;
  Crossings Cross(const Eigen::Vector2d& from, const Eigen::Vector2d& to) const;
  // Whether the segment crosses any wall or obstacle edge, or ends inside an obstacle.
  bool PathBlocked(const Eigen::Vector2d& from, const Eigen::Vector2d& to) const;

  const std::vector<std::string>& kinds() const { return kinds_; }
  int KindIndex(const std::string& kind) const;  // -1 if no obstacle has that kind

 private:
  struct Polygon {
    std::vector<Eigen::Vector2d> points;
    Eigen::Vector2d min, max;
    int kind = 0;
  };
  std::vector<Polygon> polygons_;
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> walls_;
  std::vector<std::string> kinds_;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SIM_GEOMETRY_H_
