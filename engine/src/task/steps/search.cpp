// Steps 0 (start), 1 and 7 (find the object, find the release surface): first where the memory
// says it was seen, then a turn on the spot, then vantage points on a bounded spiral.
#include <limits>

#include "../machine.hpp"

namespace youbot::engine {

double Confidence(const RememberedSighting& m, double time, const TaskConfig& config) {
  const double seen = 1.0 - std::pow(0.5, std::max(0, m.sightings));
  return seen * std::exp(-std::max(0.0, time - m.last_seen) / config.memory_decay) *
         std::pow(0.25, std::max(0, m.misses));
}

namespace machine {

core::Expected<TaskTransition> Machine::Start(const CycleMeasured& e) {
  Emit(StopBase());
  if (ArmAt(config_.camera_clear_q) && e.time - s().phase_start > 0.3) EnterStep(TaskStep::kFindObject);
  return Done();
}

void Machine::Remember(bool surface, const Eigen::Vector3d& p_WCentroid,
                       const Eigen::Vector3d& p_WNearest, int points, double top,
                       bool top_clipped) {
  std::vector<RememberedSighting>& memory = s().memory;
  // A surface is large: its centroid moves with what of it is in view.
  const double match = config_.memory_match + (surface ? 0.3 : 0.0);
  for (RememberedSighting& m : memory) {
    if (m.surface != surface || (m.p_WCentroid - p_WCentroid).head<2>().norm() > match) continue;
    // Seen again: the newest sighting counts most (the robot is usually nearer now).
    m.p_WCentroid = 0.4 * m.p_WCentroid + 0.6 * p_WCentroid;
    m.p_WNearest = p_WNearest;
    m.points = std::max(m.points, points);
    // The highest seen, from a view that saw it whole if one did (a near view may see only
    // the side below the top, a far one only what is below its upper edge).
    if (top > m.top + 0.01 || (top > m.top - 0.01 && !top_clipped)) {
      m.top_clipped = top_clipped && (top > m.top + 0.01 || m.top_clipped);
      m.top = std::max(m.top, top);
    }
    ++m.sightings;
    m.misses = 0;
    m.last_seen = s().time;
    return;
  }
  RememberedSighting m;
  m.surface = surface;
  m.p_WCentroid = p_WCentroid;
  m.p_WNearest = p_WNearest;
  m.points = points;
  m.top = top;
  m.top_clipped = top_clipped;
  m.sightings = 1;
  m.first_seen = m.last_seen = s().time;
  memory.push_back(m);
  if (memory.size() > 16) {  // the least trusted goes
    auto worst = std::min_element(memory.begin(), memory.end(), [&](const auto& a, const auto& b) {
      return Confidence(a, s().time, config_) < Confidence(b, s().time, config_);
    });
    memory.erase(worst);
  }
}

int Machine::Recall(bool surface) const {
  int best = -1;
  double best_c = config_.memory_min_confidence;
  for (std::size_t i = 0; i < out_.next.memory.size(); ++i) {
    const RememberedSighting& m = out_.next.memory[i];
    const double c = Confidence(m, out_.next.time, config_);
    if (m.surface == surface && c >= best_c) {
      best = static_cast<int>(i);
      best_c = c;
    }
  }
  return best;
}

void Machine::EnterSearchPhase(SearchPhase phase) {
  SearchState& st = In<SearchState>();
  st.phase = phase;
  st.searched = 0;
  st.last_yaw = s().pose.yaw;
  st.facing_looks = 0;
  st.goal.reset();
  ResetNavigation(&st.navigation);
  s().phase_start = s().time;
}

void Machine::LookNow(PerceptionRequest look) {
  if (!s().look_pending && s().time - s().last_look >= config_.look_period) {
    s().last_look = s().time;
    s().look_pending = true;
    out_.request = look;
  }
}

// The next vantage point (frontier-like, greedy): of the points on a 0.5 m grid within
// explore_radius_max of where the search began, not within 0.7 m of a turn made already or of
// a vantage point tried before, and
// with the chassis clear of what the navigator remembers, the one whose full turn would look
// over the most floor not looked over yet (cells of the area round the origin between the
// camera's near and far reach on the floor from a turn, view_near–view_far) per metre of the way
// there (+1 m). Empty when no point would add explore_min_gain of that area.
std::optional<Pose2d> Machine::NextVantage() {
  SearchState& st = In<SearchState>();
  const Eigen::Matrix2Xd seen =
      CalcRecentPoints(st.navigation.memory, s().time, config_.navigator.memory.map_ttl);
  const double R = config_.explore_radius_max, reach = config_.view_far;
  const double cell = 0.3;
  const int n = static_cast<int>(std::ceil((R + reach) / cell));
  std::vector<Eigen::Vector2d> unseen;
  int total = 0;
  for (int i = -n; i <= n; ++i) {
    for (int j = -n; j <= n; ++j) {
      const Eigen::Vector2d c = st.origin + cell * Eigen::Vector2d(i, j);
      if ((c - st.origin).norm() > R + 0.5) continue;  // where the sought thing may be
      ++total;
      bool covered = false;
      for (const Pose2d& v : s().search.looked_from) {
        const double d = (c - Eigen::Vector2d(v.x, v.y)).norm();
        covered = covered || (d >= config_.view_near && d <= reach);
      }
      if (!covered) unseen.push_back(c);
    }
  }
  const Eigen::Vector2d here(s().pose.x, s().pose.y);
  std::optional<Pose2d> best;
  double best_score = 0;
  const double step = config_.explore_grid;
  const int m = static_cast<int>(std::ceil(R / step));
  for (int i = -m; i <= m; ++i) {
    for (int j = -m; j <= m; ++j) {
      const Eigen::Vector2d p = st.origin + step * Eigen::Vector2d(i, j);
      if ((p - st.origin).norm() > R) continue;
      // Not where a turn was made, nor a vantage point already tried (one given up stays given up).
      bool visited = false;
      for (const Pose2d& v : s().search.looked_from) visited = visited || (p - Eigen::Vector2d(v.x, v.y)).norm() < 0.7;
      for (const Pose2d& v : s().search.vantages) visited = visited || (p - Eigen::Vector2d(v.x, v.y)).norm() < 0.7;
      for (const Pose2d& v : s().search.given_up) visited = visited || (p - Eigen::Vector2d(v.x, v.y)).norm() < 0.7;
      if (visited) continue;
      int gain = 0;
      for (const Eigen::Vector2d& c : unseen) {
        const double d = (c - p).norm();
        gain += d >= config_.view_near && d <= reach;
      }
      if (gain < config_.explore_min_gain * total) continue;
      const double score = gain / ((p - here).norm() + 1.0);
      if (score <= best_score) continue;
      const Eigen::Vector2d out = p - here;
      const Pose2d goal{p.x(), p.y(), std::atan2(out.y(), out.x())};
      if (Blocked(goal, seen)) continue;
      best_score = score;
      best = goal;
    }
  }
  ++st.vantage;
  return best;
}

core::Expected<TaskTransition> Machine::Search(const CycleMeasured& e, PerceptionRequest look,
                                               ErrorCode reason) {
  SearchState& st = In<SearchState>();
  const bool surface = look == PerceptionRequest::kLookForSurface;
  const Pose2d& pose = e.state.odometry;
  const char* what = surface ? "release surface" : "object";
  if (st.explore_start >= 0) {
    s().search.explore_seconds = e.time - st.explore_start;
    s().search.explore_distance = s().base_travel - st.travel_start;
  }
  auto give_up = [&](const std::string& why) {
    const SearchRecord& r = s().search;
    return Fail(reason, "not seen: " + std::to_string(r.looked_from.size()) + " full turns, " +
                            std::to_string(r.vantages.size()) + " vantage points (" +
                            std::to_string(r.given_up.size()) + " more given up), " +
                            Fmt(r.explore_distance) + " m explored in " + Fmt(r.explore_seconds) +
                            " s (" + why + ")");
  };
  // A navigation to `goal` (recall, explore) with what the proximity rays see; false when it
  // cannot go on (the goal blocked, no path).
  auto drive = [&](const Pose2d& goal, const std::optional<ExclusionDisc>& target, bool* arrived) {
    NavigationGoal g;
    g.X_WGoal = goal;
    g.target = target;
    st.goal = goal;
    UpdatePerceptions(config_.navigator, g, e.time, e.rays, &st.navigation);
    auto step = SolveNavigationStep(config_.navigator, g, pose, e.time, &st.navigation);
    if (!step) {
      Emit(StopBase());
      Say("search: " + step.error().message);
      return false;
    }
    *arrived = step->mode == NavigationMode::kArrived || Arrived(pose, goal, 0.08, 0.1);
    Emit(BaseCommand(*arrived ? core::BaseTwist{} : step->twist));
    return true;
  };

  switch (st.phase) {
    case SearchPhase::kRecall: {
      const auto i = static_cast<std::size_t>(st.recalled);
      if (st.recalled < 0 || i >= s().memory.size() ||
          Confidence(s().memory[i], e.time, config_) < config_.memory_min_confidence) {
        EnterSearchPhase(SearchPhase::kTurn);
        return Done();
      }
      RememberedSighting& m = s().memory[i];
      const Eigen::Vector2d d = m.p_WCentroid.head<2>() - Eigen::Vector2d(pose.x, pose.y);
      const double bearing = std::atan2(d.y(), d.x());
      const double err = core::WrapAngle(bearing - pose.yaw);
      if (e.time - s().phase_start > config_.recall_timeout) {
        ++m.misses;
        Say(std::string("the remembered ") + what + " was not seen again in " +
            Fmt(config_.recall_timeout) + " s: turning to look");
        EnterSearchPhase(SearchPhase::kTurn);
        return Done();
      }
      if (st.facing_looks >= config_.recall_looks) {
        ++m.misses;
        Say(std::string("not seen where the ") + what + " was remembered: turning to look");
        EnterSearchPhase(SearchPhase::kTurn);
        return Done();
      }
      if (d.norm() > config_.recall_range) {
        const Eigen::Vector2d p = m.p_WCentroid.head<2>() - (config_.recall_range - 0.3) * d.normalized();
        bool arrived = false;
        const std::optional<ExclusionDisc> keep =
            ExclusionDisc{m.p_WCentroid.head<2>(), surface ? 0.0 : 0.2};
        if (!drive({p.x(), p.y(), bearing}, keep, &arrived)) {
          ++m.misses;
          EnterSearchPhase(SearchPhase::kTurn);
        }
      } else if (std::abs(err) > 0.12) {
        core::BaseTwist turn;
        turn.wz = std::clamp(1.5 * err, -config_.search_yaw_rate, config_.search_yaw_rate);
        Emit(BaseCommand(turn));
      } else {
        Emit(StopBase());
      }
      LookNow(look);
      return Done();
    }
    case SearchPhase::kTurn: {
      st.searched += std::abs(core::WrapAngle(pose.yaw - st.last_yaw));
      st.last_yaw = pose.yaw;
      if (st.searched > config_.search_angle) {
        s().search.looked_from.push_back(pose);
        if (!config_.explore) return Fail(reason, "not seen in a full turn (" + Fmt(st.searched) + " rad)");
        if (st.explore_start < 0) {
          st.explore_start = e.time;
          st.travel_start = s().base_travel;
        }
        EnterSearchPhase(SearchPhase::kExplore);
        return Done();
      }
      core::BaseTwist turn;
      turn.wz = config_.search_yaw_rate;
      // Look while standing first, then turn between looks.
      Emit(BaseCommand(e.time - s().phase_start < 0.2 ? core::BaseTwist{} : turn));
      LookNow(look);
      return Done();
    }
    case SearchPhase::kExplore: {
      const SearchRecord& r = s().search;
      if (r.explore_distance > config_.explore_distance) return give_up("distance bound reached");
      if (r.explore_seconds > config_.explore_seconds) return give_up("time bound reached");
      if (!st.goal) {
        if (static_cast<int>(r.vantages.size()) >= config_.explore_vantages) {
          return give_up("every vantage point visited");
        }
        if (static_cast<int>(r.given_up.size()) >= 2 * config_.explore_vantages) {
          return give_up(std::to_string(r.given_up.size()) + " vantage points could not be reached");
        }
        const std::optional<Pose2d> next = NextVantage();
        if (!next) {
          return give_up("the floor within " + Fmt(config_.explore_radius_max) + " m is looked over");
        }
        st.goal = next;
        s().phase_start = e.time;
        ResetNavigation(&st.navigation);
        s().search.vantages.push_back(*next);
        Say(std::string("exploring for the ") + what + ": to (" + Fmt(next->x) + ", " + Fmt(next->y) + ")");
      }
      bool arrived = false;
      if (e.time - s().phase_start > config_.vantage_timeout || !drive(*st.goal, std::nullopt, &arrived)) {
        Say("vantage point not reached: the next one");
        // Given up, not visited: it does not count against the bound of vantage points.
        if (!s().search.vantages.empty()) {
          s().search.given_up.push_back(s().search.vantages.back());
          s().search.vantages.pop_back();
        }
        st.goal.reset();
        Emit(StopBase());
        return Done();
      }
      if (arrived) {
        EnterSearchPhase(SearchPhase::kTurn);
        return Done();
      }
      LookNow(look);
      return Done();
    }
  }
  return Done();
}

}  // namespace machine
}  // namespace youbot::engine
