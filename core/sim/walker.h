// Simulated walks: a graph of aisle (or path) centre lines, and a walker that follows it forever
// at about 1 m/s, choosing at random at junctions without turning straight back, and stopping now
// and then for a few seconds. Legs are generated lazily from the walker's own random stream, so
// positions do not depend on when or how often they are asked for.
#ifndef RTTLOC_CORE_SIM_WALKER_H_
#define RTTLOC_CORE_SIM_WALKER_H_

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <vector>

#include "core/sim/rng.h"

namespace rttloc::core {

struct LineSegment {
  Eigen::Vector2d from = Eigen::Vector2d::Zero();
  Eigen::Vector2d to = Eigen::Vector2d::Zero();
};

struct WalkGraph {
  std::vector<Eigen::Vector2d> nodes;
  std::vector<std::vector<int>> neighbours;  // per node, sorted

  size_t EdgeCount() const;
  std::vector<LineSegment> Edges() const;  // each edge once
};

// Splits the centre lines wherever they cross or one ends on another, merging points closer than
// `tolerance_m`, and links consecutive points along each line.
WalkGraph BuildWalkGraph(const std::vector<LineSegment>& lines, double tolerance_m = 0.05);

struct WalkerParams {
  double speed_mps = 1.0;
  double speed_spread = 0.12;           // a leg's speed is speed_mps x U(1 - spread, 1 + spread)
  double node_stop_probability = 0.10;  // chance of a stop on reaching a junction
  double edge_stop_probability = 0.08;  // chance of one stop somewhere along an edge
  double stop_min_s = 2.0;
  double stop_max_s = 8.0;
};

class Walker {
 public:
  // The walk starts at a random node at `start_time_s`; before that the walker stands there.
  Walker(WalkGraph graph, const WalkerParams& params, uint64_t seed, double start_time_s = 0.0);

  // Extends the walk as needed. Before the earliest remembered leg (see ForgetBefore) it returns
  // that leg's start.
  Eigen::Vector2d PositionAt(double t_s);
  // Drops legs that ended before `t_s`, so an endless walk needs bounded memory.
  void ForgetBefore(double t_s);
  double EarliestKnownS() const;
  double start_time_s() const { return start_time_s_; }
  const WalkGraph& graph() const { return graph_; }

 private:
  struct Leg {
    double t0_s, t1_s;
    Eigen::Vector2d from, to;
  };
  void AddLeg(double duration_s, const Eigen::Vector2d& from, const Eigen::Vector2d& to);
  void Extend();

  WalkGraph graph_;
  WalkerParams params_;
  Rng rng_;
  double start_time_s_;
  std::deque<Leg> legs_;
  double end_time_s_;
  int previous_node_ = -1;
  int current_node_ = 0;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SIM_WALKER_H_
