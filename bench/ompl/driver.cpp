// OMPL side of quadnav's planner benchmark (bench/ompl/run.py drives it). Reads a world exported
// by run.py (planning bounds, start, goal, the static obstacles' boxes already inflated by the
// drone radius + margin, exactly as quadnav's planners see them), then plans it `trials` times with
// one OMPL planner and prints one line per trial:
//   solved time_ms state_checks motion_checks raw_length simplified_length
// (lengths up to the goal itself: a path that ends within the goal threshold gets the straight
// rest to the goal added, as quadnav's paths end at the goal)
// Validity matches quadnav's BoxValidity: a state is valid when no inflated box strictly contains
// it; a motion is valid when the closed segment meets no open box (exact slab test, no sampling).
// Boxes are scanned linearly, as a typical OMPL user's checker does; the check counts let the
// algorithms be compared independently of the checkers' speed.
//
// Build: g++ -O2 -std=c++17 -I/usr/include/ompl-1.5 -I/usr/include/eigen3 driver.cpp -lompl
// Usage: driver WORLD_FILE PLANNER TRIALS SEED RANGE GOAL_BIAS GOAL_THRESHOLD TIME_LIMIT_S ITERATIONS
//   PLANNER: rrt | rrt_connect | prm | rrt_star; RANGE <= 0 keeps OMPL's default range.
//   ITERATIONS > 0 stops after that many planner iterations (RRT*, as quadnav's fixed budget:
//   OMPL's RRT* reports its solution only when it stops); 0 stops at the first exact solution.
#include <ompl/base/MotionValidator.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <array>
#include <cmath>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace ob = ompl::base;
namespace og = ompl::geometric;

struct Box {
  std::array<double, 3> lo, hi;
};

struct World {
  std::array<double, 3> bmin, bmax, start, goal;
  std::vector<Box> boxes;
};

static std::atomic<unsigned long> state_checks{0}, motion_checks{0};

static bool inside_strict(const World &w, const double *p) {
  for (const Box &b : w.boxes) {
    if (p[0] > b.lo[0] && p[0] < b.hi[0] && p[1] > b.lo[1] && p[1] < b.hi[1] && p[2] > b.lo[2] &&
        p[2] < b.hi[2])
      return true;
  }
  return false;
}

// The closed segment a->b meets the open box (quadnav's Aabb::intersects_segment).
static bool segment_hits(const Box &b, const double *a, const double *c) {
  double t0 = 0.0, t1 = 1.0;
  for (int i = 0; i < 3; ++i) {
    double d = c[i] - a[i];
    if (std::abs(d) < 1e-15) {
      if (a[i] <= b.lo[i] || a[i] >= b.hi[i]) return false;
    } else {
      double ta = (b.lo[i] - a[i]) / d, tb = (b.hi[i] - a[i]) / d;
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      if (t0 >= t1) return false;
    }
  }
  return true;
}

class BoxMotionValidator : public ob::MotionValidator {
 public:
  BoxMotionValidator(const ob::SpaceInformationPtr &si, const World &w)
      : ob::MotionValidator(si), w_(w) {}
  bool checkMotion(const ob::State *s1, const ob::State *s2) const override {
    ++motion_checks;
    const double *a = s1->as<ob::RealVectorStateSpace::StateType>()->values;
    const double *b = s2->as<ob::RealVectorStateSpace::StateType>()->values;
    for (const Box &box : w_.boxes)
      if (segment_hits(box, a, b)) return false;
    return true;
  }
  bool checkMotion(const ob::State *s1, const ob::State *s2,
                   std::pair<ob::State *, double> &last) const override {
    bool ok = checkMotion(s1, s2);
    if (!ok) {
      si_->copyState(last.first, s1);
      last.second = 0.0;
    }
    return ok;
  }

 private:
  const World &w_;
};

static World read_world(const std::string &path) {
  std::ifstream in(path);
  World w;
  std::string tag;
  size_t n = 0;
  in >> tag >> w.bmin[0] >> w.bmin[1] >> w.bmin[2] >> w.bmax[0] >> w.bmax[1] >> w.bmax[2];
  in >> tag >> w.start[0] >> w.start[1] >> w.start[2];
  in >> tag >> w.goal[0] >> w.goal[1] >> w.goal[2];
  in >> tag >> n;
  w.boxes.resize(n);
  for (Box &b : w.boxes) in >> b.lo[0] >> b.lo[1] >> b.lo[2] >> b.hi[0] >> b.hi[1] >> b.hi[2];
  if (!in) {
    std::cerr << "cannot read the world file " << path << "\n";
    std::exit(2);
  }
  return w;
}

int main(int argc, char **argv) {
  if (argc != 10) {
    std::cerr << "usage: driver WORLD PLANNER TRIALS SEED RANGE GOAL_BIAS GOAL_THRESHOLD TIME_LIMIT_S ITERATIONS\n";
    return 2;
  }
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  const World w = read_world(argv[1]);
  const std::string planner = argv[2];
  const int trials = std::stoi(argv[3]);
  ompl::RNG::setSeed(std::stoul(argv[4]));
  const double range = std::stod(argv[5]), goal_bias = std::stod(argv[6]);
  const double threshold = std::stod(argv[7]), time_limit = std::stod(argv[8]);
  const unsigned iterations = std::stoul(argv[9]);

  auto space = std::make_shared<ob::RealVectorStateSpace>(3);
  ob::RealVectorBounds bounds(3);
  for (int i = 0; i < 3; ++i) {
    bounds.setLow(i, w.bmin[i]);
    bounds.setHigh(i, w.bmax[i]);
  }
  space->setBounds(bounds);
  for (int t = 0; t < trials; ++t) {
    og::SimpleSetup ss(space);
    auto si = ss.getSpaceInformation();
    ss.setStateValidityChecker([&w](const ob::State *s) {
      ++state_checks;
      return !inside_strict(w, s->as<ob::RealVectorStateSpace::StateType>()->values);
    });
    si->setMotionValidator(std::make_shared<BoxMotionValidator>(si, w));
    ob::ScopedState<> start(space), goal(space);
    for (int i = 0; i < 3; ++i) {
      start[i] = w.start[i];
      goal[i] = w.goal[i];
    }
    ss.setStartAndGoalStates(start, goal, threshold);
    ob::PlannerPtr p;
    if (planner == "rrt") {
      auto r = std::make_shared<og::RRT>(si);
      if (range > 0) r->setRange(range);
      r->setGoalBias(goal_bias);
      p = r;
    } else if (planner == "rrt_connect") {
      auto r = std::make_shared<og::RRTConnect>(si);
      if (range > 0) r->setRange(range);
      p = r;
    } else if (planner == "rrt_star") {
      auto r = std::make_shared<og::RRTstar>(si);
      if (range > 0) r->setRange(range);
      r->setGoalBias(goal_bias);
      p = r;
    } else if (planner == "prm") {
      p = std::make_shared<og::PRM>(si);
    } else {
      std::cerr << "unknown planner " << planner << "\n";
      return 2;
    }
    ss.setPlanner(p);
    ss.setup();
    state_checks = 0;
    motion_checks = 0;
    auto pdef = ss.getProblemDefinition();
    auto ptc = iterations > 0
                   ? ob::plannerOrTerminationCondition(
                         ob::timedPlannerTerminationCondition(time_limit),
                         ob::PlannerTerminationCondition(ob::IterationTerminationCondition(iterations)))
                   : ob::plannerOrTerminationCondition(
                         ob::timedPlannerTerminationCondition(time_limit),
                         ob::exactSolnPlannerTerminationCondition(pdef));
    auto t0 = std::chrono::steady_clock::now();
    ob::PlannerStatus status = p->solve(ptc);
    auto t1 = std::chrono::steady_clock::now();
    double ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    bool solved = status == ob::PlannerStatus::EXACT_SOLUTION ||
                  (status == ob::PlannerStatus::APPROXIMATE_SOLUTION && false);
    unsigned long sc = state_checks, mc = motion_checks;
    double raw = 0.0, simplified = 0.0;
    if (solved) {
      auto &path = ss.getSolutionPath();
      // RRT and RRT* stop at a state within the goal threshold, short of the goal; quadnav's
      // paths end at the goal itself. Both lengths include the straight rest to the goal, so
      // that the two sides' paths are measured between the same two points (the rest is not
      // validity-checked: a lower bound of what reaching the goal costs).
      const auto to_goal = [&w](const og::PathGeometric &p) {
        if (p.getStateCount() == 0) return 0.0;
        const double *v =
            p.getState(p.getStateCount() - 1)->as<ob::RealVectorStateSpace::StateType>()->values;
        double d2 = 0.0;
        for (int i = 0; i < 3; ++i) d2 += (v[i] - w.goal[i]) * (v[i] - w.goal[i]);
        return std::sqrt(d2);
      };
      raw = path.length() + to_goal(path);
      og::PathSimplifier ps(si);
      og::PathGeometric copy(path);
      ps.simplifyMax(copy);
      simplified = copy.length() + to_goal(copy);
    }
    std::printf("%d %.6f %lu %lu %.4f %.4f\n", solved ? 1 : 0, ms, sc, mc, raw, simplified);
  }
  return 0;
}
