#include "core/sim/walker.h"

#include <algorithm>
#include <cmath>

namespace rttloc::core {
namespace {

double Cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Parameter along ab of the point where ab meets cd (within tolerance), if they meet.
std::vector<double> MeetingParameters(const LineSegment& ab, const LineSegment& cd,
                                      double tolerance_m) {
  std::vector<double> out;
  const Eigen::Vector2d r = ab.to - ab.from;
  const Eigen::Vector2d s = cd.to - cd.from;
  const double length = r.norm();
  if (length <= 0.0) return out;
  auto project = [&](const Eigen::Vector2d& p) {
    const double t = (p - ab.from).dot(r) / (length * length);
    const Eigen::Vector2d foot = ab.from + std::clamp(t, 0.0, 1.0) * r;
    if ((foot - p).norm() <= tolerance_m) out.push_back(std::clamp(t, 0.0, 1.0));
  };
  // cd's endpoints lying on ab (T-junctions, shared endpoints, collinear overlaps).
  project(cd.from);
  project(cd.to);
  const double denominator = Cross2(r, s);
  if (std::fabs(denominator) > 1e-12) {
    const Eigen::Vector2d ac = cd.from - ab.from;
    const double t = Cross2(ac, s) / denominator;
    const double u = Cross2(ac, r) / denominator;
    const double slack_t = tolerance_m / length;
    const double slack_u = tolerance_m / std::max(s.norm(), 1e-9);
    if (t >= -slack_t && t <= 1.0 + slack_t && u >= -slack_u && u <= 1.0 + slack_u) {
      out.push_back(std::clamp(t, 0.0, 1.0));
    }
  }
  return out;
}

}  // namespace

size_t WalkGraph::EdgeCount() const {
  size_t twice = 0;
  for (const auto& list : neighbours) twice += list.size();
  return twice / 2;
}

std::vector<LineSegment> WalkGraph::Edges() const {
  std::vector<LineSegment> edges;
  for (size_t i = 0; i < neighbours.size(); ++i) {
    for (int j : neighbours[i]) {
      if (static_cast<size_t>(j) > i) edges.push_back({nodes[i], nodes[j]});
    }
  }
  return edges;
}

WalkGraph BuildWalkGraph(const std::vector<LineSegment>& lines, double tolerance_m) {
  WalkGraph graph;
  auto node_for = [&](const Eigen::Vector2d& p) {
    for (size_t i = 0; i < graph.nodes.size(); ++i) {
      if ((graph.nodes[i] - p).norm() <= tolerance_m) return static_cast<int>(i);
    }
    graph.nodes.push_back(p);
    graph.neighbours.emplace_back();
    return static_cast<int>(graph.nodes.size() - 1);
  };
  auto link = [&](int a, int b) {
    if (a == b) return;
    auto& list = graph.neighbours[a];
    if (std::find(list.begin(), list.end(), b) == list.end()) list.push_back(b);
    auto& other = graph.neighbours[b];
    if (std::find(other.begin(), other.end(), a) == other.end()) other.push_back(a);
  };
  for (size_t i = 0; i < lines.size(); ++i) {
    std::vector<double> cuts = {0.0, 1.0};
    for (size_t j = 0; j < lines.size(); ++j) {
      if (j == i) continue;
      for (double t : MeetingParameters(lines[i], lines[j], tolerance_m)) cuts.push_back(t);
    }
    std::sort(cuts.begin(), cuts.end());
    int previous = -1;
    for (double t : cuts) {
      const int node = node_for(lines[i].from + t * (lines[i].to - lines[i].from));
      if (previous >= 0) link(previous, node);
      previous = node;
    }
  }
  for (auto& list : graph.neighbours) std::sort(list.begin(), list.end());
  return graph;
}

Walker::Walker(WalkGraph graph, const WalkerParams& params, uint64_t seed, double start_time_s)
    : graph_(std::move(graph)),
      params_(params),
      rng_(seed),
      start_time_s_(start_time_s),
      end_time_s_(start_time_s) {
  current_node_ =
      graph_.nodes.empty() ? -1 : rng_.UniformInt(static_cast<int>(graph_.nodes.size()));
}

void Walker::AddLeg(double duration_s, const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
  legs_.push_back({end_time_s_, end_time_s_ + duration_s, from, to});
  end_time_s_ += duration_s;
}

void Walker::Extend() {
  if (current_node_ < 0) {
    AddLeg(3600.0, Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero());
    return;
  }
  const Eigen::Vector2d here = graph_.nodes[current_node_];
  const std::vector<int>& options = graph_.neighbours[current_node_];
  if (options.empty()) {
    AddLeg(3600.0, here, here);
    return;
  }
  if (rng_.Bernoulli(params_.node_stop_probability)) {
    AddLeg(rng_.Uniform(params_.stop_min_s, params_.stop_max_s), here, here);
  }
  // No immediate backtracking unless the aisle is a dead end.
  std::vector<int> choices;
  for (int next : options) {
    if (next != previous_node_) choices.push_back(next);
  }
  if (choices.empty()) choices = options;
  const int next = choices[rng_.UniformInt(static_cast<int>(choices.size()))];
  const Eigen::Vector2d there = graph_.nodes[next];
  const double speed_mps =
      params_.speed_mps * rng_.Uniform(1.0 - params_.speed_spread, 1.0 + params_.speed_spread);
  const double length_m = (there - here).norm();
  if (rng_.Bernoulli(params_.edge_stop_probability)) {
    const Eigen::Vector2d middle = here + rng_.Uniform(0.2, 0.8) * (there - here);
    AddLeg((middle - here).norm() / speed_mps, here, middle);
    AddLeg(rng_.Uniform(params_.stop_min_s, params_.stop_max_s), middle, middle);
    AddLeg((there - middle).norm() / speed_mps, middle, there);
  } else {
    AddLeg(length_m / speed_mps, here, there);
  }
  previous_node_ = current_node_;
  current_node_ = next;
}

Eigen::Vector2d Walker::PositionAt(double t_s) {
  while (end_time_s_ <= t_s || legs_.empty()) Extend();
  if (t_s <= legs_.front().t0_s) return legs_.front().from;
  auto it = std::upper_bound(legs_.begin(), legs_.end(), t_s,
                             [](double t, const Leg& leg) { return t < leg.t1_s; });
  const Leg& leg = *it;
  const double span_s = leg.t1_s - leg.t0_s;
  const double fraction = span_s > 0.0 ? (t_s - leg.t0_s) / span_s : 0.0;
  return leg.from + std::clamp(fraction, 0.0, 1.0) * (leg.to - leg.from);
}

void Walker::ForgetBefore(double t_s) {
  while (legs_.size() > 1 && legs_.front().t1_s < t_s) legs_.pop_front();
}

double Walker::EarliestKnownS() const { return legs_.empty() ? start_time_s_ : legs_.front().t0_s; }

}  // namespace rttloc::core
