#include "chute/analysis/campaign.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "chute/spec/spec_json.hpp"

namespace chute::campaign {

using nlohmann::json;

namespace {

constexpr std::size_t kMaxMembers = 10000;

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> out;
  std::string part;
  std::istringstream in(path);
  while (std::getline(in, part, '.')) out.push_back(part);
  if (!path.empty() && path.back() == '.') out.push_back("");
  return out;
}

bool has_path(const json& doc, const std::string& path) {
  const json* at = &doc;
  for (const std::string& key : split_path(path)) {
    if (key.empty() || !at->is_object()) return false;
    auto it = at->find(key);
    if (it == at->end()) return false;
    at = &*it;
  }
  return at != &doc && !at->is_object();  // a leaf: a whole section is not one value
}

void set_path(json& doc, const std::string& path, const json& value) {
  json* at = &doc;
  for (const std::string& key : split_path(path)) {
    if (!at->is_object()) *at = json::object();
    at = &(*at)[key];
  }
  *at = value;
}

std::string show(const json& v) {
  std::string s = v.dump();
  return s.size() > 40 ? s.substr(0, 40) + "..." : s;
}

// {"from", "to", "step"}: from, from + step, ... up to `to` (within rounding). All integers
// give integers (seeds); otherwise values are rounded to 1e-9 so that 0.1 steps stay tidy.
std::vector<json> expand_range(const json& r, const std::string& field) {
  for (const auto& [k, v] : r.items()) {
    if (k != "from" && k != "to" && k != "step") throw SpecError(field + "." + k, "unknown field (a range has from, to, step)");
    if (!v.is_number()) throw SpecError(field + "." + k, "must be a number");
  }
  for (const char* k : {"from", "to", "step"}) {
    if (!r.contains(k)) throw SpecError(field + "." + k, "missing (a range needs from, to and step)");
  }
  const double from = r["from"].get<double>(), to = r["to"].get<double>(), step = r["step"].get<double>();
  if (!(step > 0) || !std::isfinite(step)) throw SpecError(field + ".step", "must be > 0");
  if (!(to >= from) || !std::isfinite(from) || !std::isfinite(to)) throw SpecError(field + ".to", "must be >= from");
  const double count = std::floor((to - from) / step + 1e-9) + 1;
  if (count > static_cast<double>(kMaxMembers)) {
    throw SpecError(field, "the range holds " + std::to_string(static_cast<long long>(count)) + " values, at most " +
                               std::to_string(kMaxMembers));
  }
  const bool integers = r["from"].is_number_integer() && r["to"].is_number_integer() && r["step"].is_number_integer();
  std::vector<json> out;
  for (long long k = 0; k < static_cast<long long>(count); ++k) {
    if (integers) {
      out.emplace_back(r["from"].get<long long>() + k * r["step"].get<long long>());
    } else {
      out.emplace_back(std::round((from + static_cast<double>(k) * step) * 1e9) / 1e9);
    }
  }
  return out;
}

double number(const json& doc, const char* key, double fallback, const std::string& field) {
  auto it = doc.find(key);
  if (it == doc.end()) return fallback;
  if (!it->is_number()) throw SpecError(field + "." + key, "must be a number");
  return it->get<double>();
}

}  // namespace

json value_at(const json& doc, const std::string& path) {
  const json* at = &doc;
  for (const std::string& key : split_path(path)) {
    if (!at->is_object()) return nullptr;
    auto it = at->find(key);
    if (it == at->end()) return nullptr;
    at = &*it;
  }
  return *at;
}

Member make_member(const CampaignSpec& c, const std::vector<std::pair<std::string, json>>& axes) {
  json doc = c.base;
  for (const auto& [path, value] : axes) set_path(doc, path, value);
  try {
    return Member{axes, from_json_value(doc)};
  } catch (const SpecError& e) {
    // name the axis the refusal concerns; a refusal of a field no axis sets comes from a
    // combination, and names every axis value of the member
    std::string which;
    for (const auto& [path, value] : axes) which += (which.empty() ? "" : ", ") + path + " = " + show(value);
    for (const auto& [path, value] : axes) {
      if (e.field() != path) continue;
      const std::string with = axes.size() > 1 ? " (member " + which + ")" : "";
      throw SpecError("axes." + path, "value " + show(value) + " refused" + with + ": " + e.reason());
    }
    throw SpecError("axes", "the member with " + which + " is refused: " + e.field() + ": " + e.reason());
  }
}

Member make_rerun(const CampaignSpec& c, const std::vector<std::pair<std::string, json>>& axes,
                  const std::vector<std::pair<std::string, json>>& set) {
  if (set.empty()) throw SpecError("set", "names no field to change");
  json doc = c.base;
  for (const auto& [path, value] : axes) set_path(doc, path, value);
  for (const auto& [path, value] : set) {
    const std::vector<std::string> keys = split_path(path);
    if (keys.empty() || std::find(keys.begin(), keys.end(), "") != keys.end()) {
      throw SpecError("set." + path, "must be a dotted path into the job spec");
    }
    set_path(doc, path, value);
  }
  try {
    return Member{axes, from_json_value(doc)};
  } catch (const SpecError& e) {
    for (const auto& [path, value] : set) {
      if (e.field() == path || e.field().rfind(path + ".", 0) == 0) {
        throw SpecError("set." + e.field(), "value " + show(value) + " refused: " + e.reason());
      }
    }
    throw SpecError("set", "the re-run is refused: " + e.field() + ": " + e.reason());
  }
}

CampaignSpec parse_campaign(const json& doc) {
  if (!doc.is_object()) throw SpecError("campaign", "must be a JSON object");
  for (const auto& [k, v] : doc.items()) {
    if (k != "name" && k != "base" && k != "axes" && k != "priority" && k != "bisect") {
      throw SpecError(k, "unknown field (a campaign has name, base, axes, priority, bisect)");
    }
  }
  CampaignSpec c;
  if (!doc.contains("name") || !doc["name"].is_string() || doc["name"].get<std::string>().empty()) {
    throw SpecError("name", "must be a non-empty string");
  }
  c.name = doc["name"];
  if (c.name.size() > 200) throw SpecError("name", "longer than 200 characters");
  if (doc.contains("base")) {
    if (!doc["base"].is_object()) throw SpecError("base", "must be a job spec (a JSON object)");
    c.base = doc["base"];
  }
  json canonical;
  try {
    canonical = to_json_value(from_json_value(c.base));
  } catch (const SpecError& e) {
    throw SpecError("base." + e.field(), e.reason());
  }
  if (doc.contains("priority")) {
    const json& p = doc["priority"];
    if (!p.is_number_integer() || p.get<long long>() < -1000000 || p.get<long long>() > 1000000) {
      throw SpecError("priority", "must be an integer in [-1000000, 1000000] (higher runs first)");
    }
    c.priority = p.get<int>();
  }
  if (!doc.contains("axes") || !doc["axes"].is_object()) {
    throw SpecError("axes", "must be an object of dotted spec paths to lists or ranges");
  }
  std::size_t members = 1;
  for (const auto& [path, v] : doc["axes"].items()) {
    const std::string field = "axes." + path;
    if (!has_path(canonical, path)) throw SpecError(field, "no such field in the job spec");
    Axis a{path, {}};
    if (v.is_array()) {
      a.values = v.get<std::vector<json>>();
    } else if (v.is_object()) {
      a.values = expand_range(v, field);
    } else {
      throw SpecError(field, "must be a list of values or a range {\"from\", \"to\", \"step\"}");
    }
    if (a.values.empty()) throw SpecError(field, "the list is empty");
    std::set<std::string> seen;
    for (const json& value : a.values) {
      if (!seen.insert(value.dump()).second) throw SpecError(field, "value " + show(value) + " appears twice");
      make_member(c, {{path, value}});  // each value alone on the base: names this axis
    }
    members *= a.values.size();
    if (members > kMaxMembers) {
      throw SpecError("axes", "the product of the axes exceeds " + std::to_string(kMaxMembers) + " members");
    }
    c.axes.push_back(std::move(a));
  }
  if (c.axes.empty()) throw SpecError("axes", "needs at least one axis");
  if (doc.contains("bisect")) {
    const json& b = doc["bisect"];
    if (!b.is_object()) throw SpecError("bisect", "must be an object");
    for (const auto& [k, v] : b.items()) {
      if (k != "axis" && k != "from" && k != "to" && k != "tolerance" && k != "max_members") {
        throw SpecError("bisect." + k, "unknown field (axis, from, to, tolerance, max_members)");
      }
    }
    BisectSpec s;
    if (b.contains("axis")) {
      if (!b["axis"].is_string()) throw SpecError("bisect.axis", "must be a dotted spec path");
      s.axis = b["axis"];
    }
    if (s.axis != "protocol.theta") throw SpecError("bisect.axis", "only protocol.theta can be bisected");
    s.from = number(b, "from", s.from, "bisect");
    s.to = number(b, "to", s.to, "bisect");
    s.tolerance = number(b, "tolerance", s.tolerance, "bisect");
    if (!(s.from > 0 && s.from < 90)) throw SpecError("bisect.from", "must be in (0, 90) degrees");
    if (!(s.to > s.from && s.to < 90)) throw SpecError("bisect.to", "must be in (from, 90) degrees");
    if (!(s.tolerance > 0)) throw SpecError("bisect.tolerance", "must be > 0 degrees");
    if (b.contains("max_members")) {
      if (!b["max_members"].is_number_integer() || b["max_members"].get<long long>() < 2 ||
          b["max_members"].get<long long>() > 100) {
        throw SpecError("bisect.max_members", "must be an integer in [2, 100]");
      }
      s.max_members = b["max_members"].get<int>();
    }
    make_member(c, {{s.axis, s.from}});
    make_member(c, {{s.axis, s.to}});
    c.bisect = s;
  }
  for (const Member& m : expand(c)) (void)m;  // every combination through the job-spec parser
  return c;
}

CampaignSpec load_campaign_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw SpecError("file", "cannot read " + path);
  std::stringstream text;
  text << in.rdbuf();
  json doc;
  try {
    doc = json::parse(text.str());
  } catch (const json::parse_error& e) {
    throw SpecError("file", path + " is not JSON: " + e.what());
  }
  return parse_campaign(doc);
}

json to_json(const CampaignSpec& c) {
  json axes = json::object();
  for (const Axis& a : c.axes) axes[a.path] = a.values;
  json out = {{"name", c.name}, {"base", c.base}, {"axes", axes}, {"priority", c.priority}};
  if (c.bisect) {
    out["bisect"] = {{"axis", c.bisect->axis},
                     {"from", c.bisect->from},
                     {"to", c.bisect->to},
                     {"tolerance", c.bisect->tolerance},
                     {"max_members", c.bisect->max_members}};
  }
  return out;
}

std::vector<Member> expand(const CampaignSpec& c) {
  std::vector<Member> out;
  std::vector<std::size_t> at(c.axes.size(), 0);
  if (c.axes.empty()) return out;
  while (true) {
    std::vector<std::pair<std::string, json>> values;
    for (std::size_t a = 0; a < c.axes.size(); ++a) values.emplace_back(c.axes[a].path, c.axes[a].values[at[a]]);
    out.push_back(make_member(c, values));
    std::size_t a = c.axes.size();
    while (a > 0) {
      --a;
      if (++at[a] < c.axes[a].values.size()) break;
      at[a] = 0;
      if (a == 0) return out;
    }
  }
}

std::vector<std::vector<std::pair<std::string, json>>> bisect_groups(const CampaignSpec& c) {
  std::vector<std::vector<std::pair<std::string, json>>> groups;
  if (!c.bisect) return groups;
  groups.emplace_back();
  for (const Axis& a : c.axes) {
    if (a.path == c.bisect->axis) continue;
    const std::size_t n = a.path == "seed" ? 1 : a.values.size();
    std::vector<std::vector<std::pair<std::string, json>>> next;
    for (const auto& g : groups) {
      for (std::size_t k = 0; k < n; ++k) {
        next.push_back(g);
        next.back().emplace_back(a.path, a.values[k]);
      }
    }
    groups = std::move(next);
  }
  return groups;
}

const char* to_string(FlowPhase p) {
  switch (p) {
    case FlowPhase::sfd: return "sfd";
    case FlowPhase::intermittent: return "intermittent";
    case FlowPhase::jammed: return "jammed";
    case FlowPhase::unknown: return "unknown";
  }
  return "unknown";
}

FlowPhase phase_of_status(const std::string& s) {
  if (s == "completed") return FlowPhase::sfd;
  if (s == "not_steady") return FlowPhase::intermittent;
  if (s == "jammed") return FlowPhase::jammed;
  return FlowPhase::unknown;
}

Theta1Bracket theta1_bracket(const std::vector<AngleOutcome>& outcomes) {
  Theta1Bracket b;
  for (const AngleOutcome& o : outcomes) {
    if (o.phase == FlowPhase::sfd && !(o.theta >= b.hi)) b.hi = o.theta;
  }
  for (const AngleOutcome& o : outcomes) {
    if (!o.phase || *o.phase == FlowPhase::sfd || *o.phase == FlowPhase::unknown) continue;
    if (b.hi == b.hi && o.theta > b.hi) {
      b.non_monotonic = true;
    } else if (!(o.theta <= b.lo)) {
      b.lo = o.theta;
    }
  }
  return b;
}

BisectStep next_angle(const std::vector<AngleOutcome>& outcomes, const BisectSpec& spec) {
  BisectStep step;
  step.bracket = theta1_bracket(outcomes);
  const auto tried = [&](double theta) {
    return std::any_of(outcomes.begin(), outcomes.end(),
                       [&](const AngleOutcome& o) { return std::fabs(o.theta - theta) < 1e-9; });
  };
  if (std::any_of(outcomes.begin(), outcomes.end(), [](const AngleOutcome& o) { return !o.phase; })) {
    step.action = BisectStep::Action::wait;
    step.note = "waiting for an unfinished angle";
    return step;
  }
  const auto run = [&](double theta, const char* note) {
    if (static_cast<int>(outcomes.size()) >= spec.max_members) {
      step.note = "stopped: max_members angles run";
      return step;
    }
    step.action = BisectStep::Action::run;
    step.theta = std::round(theta * 1e6) / 1e6;
    step.note = note;
    return step;
  };
  const Theta1Bracket& b = step.bracket;
  if (b.hi != b.hi) {
    if (!tried(spec.to)) return run(spec.to, "no steady flow yet: trying the top of the range");
    step.note = "no steady flow up to the top of the range";
    return step;
  }
  if (b.lo != b.lo) {
    if (b.hi > spec.from && !tried(spec.from)) return run(spec.from, "steady at every angle: trying the bottom of the range");
    step.note = "steady at the bottom of the range: theta_1 is below it";
    return step;
  }
  if (b.hi - b.lo <= spec.tolerance) {
    step.note = "bracket narrower than the tolerance";
    return step;
  }
  return run(0.5 * (b.lo + b.hi), "halving the bracket");
}

}  // namespace chute::campaign
