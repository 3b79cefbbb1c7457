#include "deflash/kinematics/reach.hpp"

#include <algorithm>
#include <cmath>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"
#include "internal.hpp"

namespace deflash::kinematics {
namespace {

constexpr double kDeg = kPi / 180;

struct Walk {
  bool ok = false;
  std::size_t reached = 0;  // poses done before the failure
  int joint = -1;
  std::string reason;
  std::vector<Joints> joints;
  std::vector<double> margins;
  double min_margin = 1e300;
};

std::string joint_name(int j) { return "joint " + std::to_string(j + 1); }

std::string deg_text(double rad) { return format_fixed(rad / kDeg, 1) + " deg"; }

std::string limit_text(const RobotModel& m, int j) {
  return "[" + deg_text(m.limits[std::size_t(j)].min_rad) + ", " + deg_text(m.limits[std::size_t(j)].max_rad) + "]";
}

// continued: the segment starts where the previous one ended (start_reference): its first pose must be a
// small step from there too.
Walk walk(const RobotModel& m, const ReachSegment& segment, int configuration, const Joints& start_reference,
          bool continued, const ReachOptions& o) {
  Walk w;
  Joints previous = start_reference;
  for (std::size_t i = 0; i < segment.T_base_to_flange.size(); ++i) {
    const auto solutions = inverse(m, segment.T_base_to_flange[i]);
    const IkSolution* s = nullptr;
    for (const IkSolution& candidate : solutions)
      if (candidate.configuration == configuration) s = &candidate;
    w.reached = i;
    if (!s) {
      w.reason = solutions.empty() ? "out of reach (no inverse-kinematics solution)"
                                   : "configuration " + std::to_string(configuration) +
                                         " has no solution here (the arm would have to change configuration)";
      return w;
    }
    Joints q{};
    if (!nearest_within_limits(m, s->q, previous, q)) {
      for (int j = 0; j < 6; ++j) {
        const double v = s->q[std::size_t(j)];
        bool inside = false;
        for (int k = -3; k <= 3 && !inside; ++k) {
          const double t = v + k * 2 * kPi;
          inside = t >= m.limits[std::size_t(j)].min_rad && t <= m.limits[std::size_t(j)].max_rad;
        }
        if (!inside) {
          w.joint = j;
          w.reason = joint_name(j) + " at " + deg_text(v) + " is outside its limits " + limit_text(m, j);
          break;
        }
      }
      return w;
    }
    if (i > 0 || continued) {
      for (int j = 0; j < 6; ++j) {
        const double step = std::abs(q[std::size_t(j)] - previous[std::size_t(j)]);
        if (step > o.max_joint_step_deg * kDeg) {
          w.joint = j;
          // The small step may exist one turn further, beyond the joint's limit: a wrist that winds along a
          // closed outline runs out of turns. Said as a limit, so that check_reach tries the other start turn.
          const double v = s->q[std::size_t(j)], p = previous[std::size_t(j)];
          const double nearest_turn = v + std::round((p - v) / (2 * kPi)) * 2 * kPi;
          if (std::abs(nearest_turn - p) <= o.max_joint_step_deg * kDeg)
            w.reason = joint_name(j) + " would pass its limits " + limit_text(m, j) + " at " + deg_text(nearest_turn) +
                       " (inside them it would have to turn " + deg_text(step) + " back from the previous pose)";
          else
            w.reason = joint_name(j) + " would turn " + deg_text(step) + " from the previous pose (more than " +
                       format_number(o.max_joint_step_deg) + " deg): a configuration change or a singularity on the way";
          return w;
        }
      }
    }
    int joint = -1;
    const double limit_margin = joint_limit_margin_deg(m, q, &joint);
    if (limit_margin < o.min_joint_limit_margin_deg) {
      w.joint = joint;
      w.reason = joint_name(joint) + " at " + deg_text(q[std::size_t(joint)]) + " is " + format_fixed(limit_margin, 2) +
                 " deg from its limits " + limit_text(m, joint) + " (robot.reach.min_joint_limit_margin_deg = " +
                 format_number(o.min_joint_limit_margin_deg) + ")";
      return w;
    }
    const SingularityMargins sm = singularity_margins(m, q);
    if (sm.wrist_deg < o.min_singularity_margin_deg || sm.elbow_deg < o.min_singularity_margin_deg) {
      const bool wrist = sm.wrist_deg <= sm.elbow_deg;
      w.joint = wrist ? 4 : 2;
      w.reason = std::string(wrist ? "wrist" : "elbow") + " singularity: " + joint_name(w.joint) + " is " +
                 format_fixed(wrist ? sm.wrist_deg : sm.elbow_deg, 2) +
                 " deg from it (robot.reach.min_singularity_margin_deg = " + format_number(o.min_singularity_margin_deg) + ")";
      return w;
    }
    if (sm.shoulder_deg < o.min_shoulder_margin_deg) {
      w.joint = 0;
      w.reason = "shoulder singularity: " + format_fixed(sm.shoulder_deg, 2) +
                 " deg from it (robot.reach.min_shoulder_margin_deg = " + format_number(o.min_shoulder_margin_deg) + ")";
      return w;
    }
    const double margin = std::min({limit_margin, sm.wrist_deg, sm.elbow_deg});
    w.joints.push_back(q);
    w.margins.push_back(margin);
    w.min_margin = std::min(w.min_margin, margin);
    previous = q;
  }
  w.reached = segment.T_base_to_flange.size();
  w.ok = true;
  return w;
}

}  // namespace

void validate(const ReachOptions& o, const std::string& what) {
  auto check = [&](double v, double lo, double hi, const char* key) {
    require(std::isfinite(v) && v >= lo && v <= hi, what + "." + key + ": " + format_number(v) +
                                                        " is out of range (must be in [" + format_number(lo) + ", " +
                                                        format_number(hi) + "])");
  };
  check(o.min_joint_limit_margin_deg, 0, 90, "min_joint_limit_margin_deg");
  check(o.min_singularity_margin_deg, 0, 45, "min_singularity_margin_deg");
  check(o.min_shoulder_margin_deg, 0, 45, "min_shoulder_margin_deg");
  check(o.max_joint_step_deg, 0.01, 180, "max_joint_step_deg");
  require((o.allowed_configurations & 0xFFu) != 0, what + ".allowed_configurations: allows none of the 8 configurations");
}

namespace {

ReachResult check_once(const RobotModel& m, const std::vector<ReachSegment>& segments, const ReachOptions& o) {
  ReachResult result;
  result.min_margin_deg = 1e300;
  Joints reference = o.reference;
  int previous_configuration = -1;
  for (std::size_t k = 0; k < segments.size(); ++k) {
    const ReachSegment& segment = segments[k];
    if (segment.T_base_to_flange.empty()) {
      result.configuration.push_back(previous_configuration);
      result.joints.emplace_back();
      result.margin_deg.emplace_back();
      continue;
    }
    Walk best, farthest;
    bool have_best = false, have_farthest = false;
    std::vector<int> order;
    if (previous_configuration >= 0) order.push_back(previous_configuration);
    for (int c = 0; c < 8; ++c)
      if (c != previous_configuration) order.push_back(c);
    for (int c : order) {
      if (!(o.allowed_configurations & (1u << c))) continue;
      Walk w = walk(m, segment, c, reference, previous_configuration >= 0, o);
      if (w.ok) {
        if (!have_best || w.min_margin > best.min_margin) {
          best = std::move(w);
          best.joint = c;  // remembers the configuration
          have_best = true;
        }
        if (previous_configuration >= 0) break;  // keep the configuration when it serves
      } else if (!have_farthest || w.reached > farthest.reached) {
        farthest = std::move(w);
        have_farthest = true;
      }
    }
    if (!have_best) {
      result.ok = false;
      if (!have_farthest) farthest.reason = "no allowed configuration (robot.reach.allowed_configurations)";
      result.failed_segment = k;
      result.failed_pose = farthest.reached;
      result.failed_joint = farthest.joint;
      result.reason = segment.label + ", pose " + std::to_string(farthest.reached + 1) + " of " +
                      std::to_string(segment.T_base_to_flange.size()) + ": " + farthest.reason;
      if (result.min_margin_deg > 1e299) result.min_margin_deg = 0;
      return result;
    }
    previous_configuration = best.joint;
    result.configuration.push_back(best.joint);
    reference = best.joints.back();
    result.min_margin_deg = std::min(result.min_margin_deg, best.min_margin);
    result.joints.push_back(std::move(best.joints));
    result.margin_deg.push_back(std::move(best.margins));
  }
  if (result.min_margin_deg > 1e299) result.min_margin_deg = 0;
  result.ok = true;
  return result;
}

// a got further along the job than b (an ok result is as far as it gets).
bool further(const ReachResult& a, const ReachResult& b) {
  if (b.ok) return false;
  return a.ok || a.failed_segment > b.failed_segment || (a.failed_segment == b.failed_segment && a.failed_pose > b.failed_pose);
}

}  // namespace

ReachResult check_reach(const RobotModel& m, const std::vector<ReachSegment>& segments, const ReachOptions& o) {
  validate(o);
  ReachResult result = check_once(m, segments, o);
  // A joint with more than a full turn of range (UR joints, ABB axes 4 and 6) that runs into a limit may
  // have started on the wrong turn: start it a turn higher or lower and keep what gets further.
  ReachOptions shifted = o;
  for (int attempt = 0; attempt < 3 && !result.ok; ++attempt) {
    const int j = result.failed_joint;
    if (j < 0 || result.reason.find("limits") == std::string::npos) break;
    const JointLimit& lim = m.limits[std::size_t(j)];
    if (lim.max_rad - lim.min_rad <= 2 * kPi) break;
    ReachResult best = result;
    ReachOptions best_options = shifted;
    for (const double turn : {2 * kPi, -2 * kPi}) {
      ReachOptions candidate = shifted;
      candidate.reference[std::size_t(j)] += turn;
      ReachResult r = check_once(m, segments, candidate);
      if (further(r, best)) {
        best = std::move(r);
        best_options = candidate;
      }
    }
    if (!further(best, result)) break;
    result = std::move(best);
    shifted = best_options;
  }
  return result;
}

}  // namespace deflash::kinematics
