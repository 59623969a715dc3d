#pragma once
// Campaigns: a family of job specs over axes of a base spec, and the adaptive search of the
// phase diagram's lower limit of steady flow, theta_1(W). Pure functions: the daemon
// (server/campaigns.*) stores and runs what these decide. docs/campaigns.md has the format.
//
//   {"name": "...", "base": {<job spec>},
//    "axes": {"geometry.W": [5, 10], "protocol.theta": {"from": 40, "to": 60, "step": 5}, "seed": [1, 2]},
//    "priority": -1,
//    "bisect": {"axis": "protocol.theta", "from": 20, "to": 70, "tolerance": 1, "max_members": 10}}
//
// Members are the product of the axes (axes in the order written, the last varying fastest).
// Each axis is a dotted path into the job spec; every member is validated by the job-spec
// parser, and a bad axis is refused (SpecError naming "axes.<path>") before anything exists.
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "chute/spec/spec.hpp"

namespace chute::campaign {

struct Axis {
  std::string path;                    ///< dotted path into the job spec, e.g. "geometry.W"
  std::vector<nlohmann::json> values;  ///< at least one
};

/// Adaptive bisection of the phase diagram: for every combination of the other axes (seeds
/// apart: the first seed only), angles are added between the highest angle without steady
/// flow and the lowest angle with it, until they are less than `tolerance` apart.
struct BisectSpec {
  std::string axis = "protocol.theta";
  double from = 20.0;        ///< lowest angle tried [deg]
  double to = 70.0;          ///< highest angle tried [deg]
  double tolerance = 1.0;    ///< bracket width at which the search stops [deg], > 0
  int max_members = 10;      ///< angles per group at most, grid members included
};

struct CampaignSpec {
  std::string name;
  nlohmann::json base = nlohmann::json::object();  ///< the job spec as given
  std::vector<Axis> axes;
  int priority = -1;         ///< of every member job: below single jobs (0) by default
  std::optional<BisectSpec> bisect;
};

/// One member: its axis values (in axis order) and its validated spec.
struct Member {
  std::vector<std::pair<std::string, nlohmann::json>> axes;
  Spec spec;
};

/// Parses and checks a campaign document: the name, the base spec, every axis (known path,
/// non-empty list or valid range, values the job spec accepts) and every member. Throws
/// SpecError naming the field ("axes.protocol.theta", "base.geometry.W", "bisect.tolerance").
CampaignSpec parse_campaign(const nlohmann::json& doc);
/// Reads a campaign file (a preset such as campaigns/paper-part1.json); throws SpecError.
CampaignSpec load_campaign_file(const std::string& path);
/// The document back, canonical (ranges expanded): the campaign's identity.
nlohmann::json to_json(const CampaignSpec& c);

/// Every member of the grid, the product of the axes.
std::vector<Member> expand(const CampaignSpec& c);
/// The member with `axes` set on the base spec; throws SpecError naming "axes.<path>".
Member make_member(const CampaignSpec& c, const std::vector<std::pair<std::string, nlohmann::json>>& axes);
/// A re-run of the member with `axes`: those on the base spec, then `set` (dotted path ->
/// value) on top, e.g. {"numerics.model": "explicit"}, which gives an auto campaign's member
/// the paper's numerics (k_n, dt, L_X and skin at their defaults). Throws SpecError naming
/// "set.<path>", or "set" for a refusal that no path of `set` names.
Member make_rerun(const CampaignSpec& c, const std::vector<std::pair<std::string, nlohmann::json>>& axes,
                  const std::vector<std::pair<std::string, nlohmann::json>>& set);
/// The groups of the bisection: every combination of the axes other than the bisected one
/// and the seed, with the seed at its first value. Empty without bisect.
std::vector<std::vector<std::pair<std::string, nlohmann::json>>> bisect_groups(const CampaignSpec& c);
/// The value at a dotted path of a JSON document, or null.
nlohmann::json value_at(const nlohmann::json& doc, const std::string& path);

// --- the phase diagram ---

/// What a run's end says of the flow, in the paper's words (section 3.1): a steady fully
/// developed flow, an intermittent (not steady) flow, or a jammed pile at rest.
enum class FlowPhase { sfd, intermittent, jammed, unknown };
const char* to_string(FlowPhase p);
/// completed -> sfd, not_steady -> intermittent, jammed -> jammed; capped, failed and
/// cancelled runs say nothing (unknown).
FlowPhase phase_of_status(const std::string& job_status);

struct AngleOutcome {
  double theta = 0;                  ///< [deg]
  std::optional<FlowPhase> phase;    ///< nullopt: not finished yet
};

/// The bracket of theta_1 from outcomes: `hi` the lowest angle with steady flow, `lo` the
/// highest angle below it without (jammed or intermittent). NaN where there is none.
struct Theta1Bracket {
  double lo = std::numeric_limits<double>::quiet_NaN();
  double hi = std::numeric_limits<double>::quiet_NaN();
  bool non_monotonic = false;  ///< some angle above hi did not flow steadily
  bool closed() const { return lo == lo && hi == hi; }
};
Theta1Bracket theta1_bracket(const std::vector<AngleOutcome>& outcomes);

struct BisectStep {
  enum class Action { run, wait, done };
  Action action = Action::done;
  double theta = 0;          ///< the angle to run next (run)
  Theta1Bracket bracket;
  std::string note;          ///< why it waits or stops
};
/// The next step of the search for one group: wait while an angle is unfinished, run the
/// ends of the range when the bracket is open, else halve the bracket until it is narrower
/// than the tolerance or the group holds max_members angles.
BisectStep next_angle(const std::vector<AngleOutcome>& outcomes, const BisectSpec& b);

}  // namespace chute::campaign
