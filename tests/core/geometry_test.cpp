#include "core/geometry.h"

#include <gtest/gtest.h>

namespace rttloc::core {
namespace {

TEST(GeometryTest, PointInPolygonAndSegmentIntersection) {
  const std::vector<Eigen::Vector2d> l_shape = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  EXPECT_TRUE(PointInPolygon({0.5, 1.5}, l_shape));
  EXPECT_TRUE(PointInPolygon({1.5, 0.5}, l_shape));
  EXPECT_FALSE(PointInPolygon({1.5, 1.5}, l_shape));
  EXPECT_FALSE(PointInPolygon({-0.1, 0.5}, l_shape));
  EXPECT_TRUE(SegmentsIntersect({0, 0}, {2, 2}, {0, 2}, {2, 0}));
  EXPECT_FALSE(SegmentsIntersect({0, 0}, {1, 1}, {2, 0}, {3, 1}));
  EXPECT_TRUE(SegmentsIntersect({0, 0}, {2, 0}, {1, 0}, {1, 1}));   // touching counts
  EXPECT_FALSE(SegmentsIntersect({0, 0}, {1, 0}, {2, 0}, {3, 0}));  // collinear, apart
}

TEST(GeometryTest, CrossingIsStrictOnThePathAndHalfOpenOnTheEdge) {
  EXPECT_TRUE(SegmentsCross({0, 0}, {2, 2}, {0, 2}, {2, 0}));
  EXPECT_FALSE(SegmentsCross({0, 0}, {1, 0}, {1, -1}, {1, 1}));  // ends on the edge: no crossing
  // Through a shared vertex: exactly one of the two edges meeting there counts.
  const Eigen::Vector2d a(0, -1), b(0, 1), vertex(0, 0);
  EXPECT_NE(SegmentsCross({-1, 0}, {1, 0}, a, vertex), SegmentsCross({-1, 0}, {1, 0}, vertex, b));
  EXPECT_FALSE(SegmentsCross({0, 0}, {2, 0}, {0, 0}, {2, 0}));  // parallel never crosses
}

TEST(GeometryTest, DistanceToSegmentClampsToTheEnds) {
  EXPECT_DOUBLE_EQ(DistanceToSegment({1, 2}, {0, 0}, {2, 0}), 2.0);
  EXPECT_DOUBLE_EQ(DistanceToSegment({5, 4}, {0, 0}, {2, 0}), 5.0);
  EXPECT_DOUBLE_EQ(DistanceToSegment({3, 4}, {0, 0}, {0, 0}), 5.0);
}

}  // namespace
}  // namespace rttloc::core
