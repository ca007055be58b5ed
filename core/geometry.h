// Plane geometry shared by the grid (which cells an obstacle covers, which cell edges a wall
// closes) and the simulator (which walls a radio path crosses).
#ifndef RTTLOC_CORE_GEOMETRY_H_
#define RTTLOC_CORE_GEOMETRY_H_

#include <Eigen/Core>
#include <vector>

namespace rttloc::core {

// Even-odd rule; points exactly on an edge may fall either way.
bool PointInPolygon(const Eigen::Vector2d& point, const std::vector<Eigen::Vector2d>& polygon);
// Whether segments [a, b] and [c, d] share a point (touching counts).
bool SegmentsIntersect(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                       const Eigen::Vector2d& d);
// True when segment ab crosses cd at a point interior to ab; on cd the interval is half-open
// [c, d), so a path through a polygon's vertex crosses exactly one of the two edges that meet
// there. Parallel segments never cross.
bool SegmentsCross(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                   const Eigen::Vector2d& d);
double DistanceToSegment(const Eigen::Vector2d& point, const Eigen::Vector2d& a,
                         const Eigen::Vector2d& b);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_GEOMETRY_H_
