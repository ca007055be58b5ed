// A site's obstacles and walls prepared for fast "is this point free" and "what does this path
// cross" queries: the simulator's, and the RSSI model's crossing losses (core/crossing_loss.h).
#ifndef RTTLOC_CORE_OBSTACLE_INDEX_H_
#define RTTLOC_CORE_OBSTACLE_INDEX_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/geometry.h"
#include "core/site.h"

namespace rttloc::core {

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

#endif  // RTTLOC_CORE_OBSTACLE_INDEX_H_
