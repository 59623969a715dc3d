#include "server/campaigns.hpp"

#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <sstream>

#include "chute/analysis/campaign_report.hpp"
#include "chute/spec/spec_json.hpp"
#include "server/http_errors.hpp"
#include "server/job_json.hpp"
#include "server/sha256.hpp"

namespace chute::server {

using nlohmann::json;

namespace {

constexpr const char* kCreated = "campaign_created";
constexpr const char* kMemberAdded = "member_added";
constexpr const char* kMemberFinished = "member_finished";
constexpr const char* kFitPublished = "fit_published";
constexpr const char* kCompleted = "campaign_completed";
constexpr const char* kCancelled = "campaign_cancelled";
constexpr const char* kResumed = "campaign_resumed";
constexpr const char* kStreamPrefix = "campaign-";

// Without a measured rate: the dense bed on one thread, docs/benchmark.md (runs T to X).
constexpr double kFallbackRate = 1.8e7;  // particle-steps per second per thread

bool member_done(JobStatus s) { return is_final(s) && s != JobStatus::cancelled; }

json axes_json(const std::vector<std::pair<std::string, json>>& axes) {
  json out = json::object();
  for (const auto& [path, value] : axes) out[path] = value;
  return out;
}

// "2026-12-14T17:47:03.123Z" -> seconds since the epoch; NaN when unreadable.
double epoch_s(const std::string& t) {
  std::tm tm{};
  int ms = 0;
  if (std::sscanf(t.c_str(), "%d-%d-%dT%d:%d:%d.%dZ", &tm.tm_year, &tm.tm_mon, &tm.tm_mday, &tm.tm_hour, &tm.tm_min,
                  &tm.tm_sec, &ms) < 6) {
    return std::nan("");
  }
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  return static_cast<double>(timegm(&tm)) + ms / 1000.0;
}

// Steps of a member at most: the whole protocol, or its max_steps.
double steps_bound(const Spec& s) {
  const double t = s.protocol.t_start + s.protocol.t_transient_max + s.protocol.t_sample;
  double steps = std::ceil(t / time_step(s));
  if (s.numerics.max_steps) steps = std::min(steps, static_cast<double>(*s.numerics.max_steps));
  return steps;
}

void apply_event(Campaign& c, const Event& e) {
  const json d = json::parse(e.data);
  c.version = e.version;
  if (e.type == kCreated) {
    c.id = e.stream.substr(std::string(kStreamPrefix).size());
    c.spec_json = d.at("spec");
    c.spec = campaign::parse_campaign(c.spec_json);
    c.planned = d.value("members", std::size_t{0});
    c.estimate = d.value("estimate", json(nullptr));
    c.created_at = e.time;
  } else if (e.type == kMemberAdded) {
    c.members.push_back({d.at("job"), d.at("axes"), d.value("adaptive", false), d.value("rerun_of", std::string()),
                         d.value("set", json::object())});
    c.completed = false;  // a member added to a completed campaign (a re-run) reopens it
  } else if (e.type == kMemberFinished) {
    c.finished[d.at("job")] = d.at("status");
    if (c.completed) c.completed = false;  // a resumed member ended again
  } else if (e.type == kCompleted) {
    c.completed = true;
    c.completed_at = e.time;
  } else if (e.type == kCancelled) {
    c.cancelled = true;
  } else if (e.type == kResumed) {
    c.cancelled = false;
    c.completed = false;
  }
}

}  // namespace

struct CampaignService::Row {
  CampaignMember member;
  std::optional<JobSnapshot> job;
  json spec;     // canonical job spec
  json scalars;  // the result's scalars, or null
};

CampaignService::CampaignService(EventStore& store, JobService& jobs, double poll_s)
    : store_(store), jobs_(jobs), poll_s_(poll_s) {}

CampaignService::~CampaignService() { shutdown(); }

void CampaignService::start() {
  {
    std::lock_guard lock(mu_);
    std::set<std::string> unreadable;
    for (const Event& e : store_.read_all()) {
      if (e.stream.rfind(kStreamPrefix, 0) != 0) continue;
      const std::string id = e.stream.substr(std::string(kStreamPrefix).size());
      if (unreadable.count(id)) continue;
      try {
        apply_event(campaigns_[id], e);
      } catch (const std::exception& ex) {
        // a document this version refuses (or a damaged event): the campaign is left out,
        // its members stay ordinary jobs
        std::fprintf(stderr, "chuted: campaign %s left out: %s\n", id.c_str(), ex.what());
        campaigns_.erase(id);
        unreadable.insert(id);
      }
    }
    stop_ = false;
  }
  watcher_ = std::thread([this] {
    std::unique_lock lock(mu_);
    while (!stop_) {
      lock.unlock();
      try {
        poll();
      } catch (const std::exception&) {
        // a store or job-service refusal (shutting down, queue full): the next pass retries
      }
      lock.lock();
      cv_.wait_for(lock, std::chrono::duration<double>(poll_s_), [this] { return stop_; });
    }
  });
}

void CampaignService::shutdown() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (watcher_.joinable()) watcher_.join();
}

void CampaignService::append_locked(Campaign& c, const std::vector<NewEvent>& events) {
  const std::vector<Event> stored = store_.append(stream_of(c.id), c.version, events);
  for (const Event& e : stored) apply_event(c, e);
}

void CampaignService::add_member_locked(Campaign& c, const campaign::Member& m, bool adaptive) {
  // the bisection's angles go before the rest of the grid (each waits for the one before it),
  // never above single jobs
  const int priority = adaptive && c.spec.priority < 0 ? c.spec.priority + 1 : c.spec.priority;
  const SubmitOutcome out = jobs_.submit(m.spec, priority);
  const json axes = axes_json(m.axes);
  const bool known = std::any_of(c.members.begin(), c.members.end(),
                                 [&](const CampaignMember& x) { return x.job == out.job.job.id; });
  if (known) return;
  append_locked(c, {{kMemberAdded, json{{"job", out.job.job.id}, {"axes", axes}, {"adaptive", adaptive},
                                        {"created", out.created}}
                                       .dump()}});
}

json CampaignService::estimate(const std::vector<campaign::Member>& members) const {
  // particle-steps per second per thread, measured on the jobs this daemon ran
  std::vector<double> rates;
  const JobTable table = jobs_.table();
  for (const auto& [id, job] : table.jobs()) {
    if (job.progress.steps_per_s <= 0) continue;
    try {
      const Spec s = parse_stored_spec(job.spec_json);
      rates.push_back(job.progress.steps_per_s * static_cast<double>(grain_count(s)) / std::max(1, job.threads));
    } catch (const SpecError&) {
    }
  }
  double rate = kFallbackRate;
  std::string source = "docs/benchmark.md (dense bed, one thread); no job has run here yet";
  if (!rates.empty()) {
    std::nth_element(rates.begin(), rates.begin() + rates.size() / 2, rates.end());
    rate = rates[rates.size() / 2];
    source = "median over " + std::to_string(rates.size()) + " jobs run by this daemon";
  }
  double total = 0;
  json per = json::array();
  for (const campaign::Member& m : members) {
    const double ps = static_cast<double>(grain_count(m.spec)) * steps_bound(m.spec);
    total += ps / rate;
    per.push_back(ps / rate);
  }
  return {{"particle_steps_per_s_per_thread", rate}, {"rate_source", source},
          {"cpu_s_total", total},                     {"cpu_s_per_member", per},
          {"note", "upper bounds: every member runs its whole transient budget (or max_steps)"}};
}

CampaignService::Submitted CampaignService::submit(const json& doc) {
  const campaign::CampaignSpec spec = campaign::parse_campaign(doc);
  const json canonical = campaign::to_json(spec);
  const std::string id = sha256_hex(canonical.dump()).substr(0, 16);
  const std::vector<campaign::Member> members = campaign::expand(spec);
  for (const campaign::Member& m : members) jobs_.check_submittable(m.spec);
  json cost = estimate(members);
  if (spec.base.value("numerics", json::object()).value("model", "explicit") != "auto") {
    campaign::CampaignSpec autospec = spec;
    autospec.base["numerics"]["model"] = "auto";
    cost["auto"] = estimate(campaign::expand(autospec))["cpu_s_total"];
  }
  std::lock_guard lock(mu_);
  auto it = campaigns_.find(id);
  if (it != campaigns_.end()) return {view_locked(it->second), false};
  Campaign& c = campaigns_[id];
  c.id = id;
  try {
    append_locked(c, {{kCreated, json{{"spec", canonical}, {"members", members.size()}, {"estimate", cost}}.dump()}});
  } catch (...) {
    campaigns_.erase(id);
    throw;
  }
  for (const campaign::Member& m : members) add_member_locked(c, m, false);
  return {view_locked(c), true};
}

const Campaign& CampaignService::find_locked(const std::string& id) const {
  auto it = campaigns_.find(id);
  if (it == campaigns_.end()) throw ServiceError(ErrorKind::not_found, "not_found", "no campaign " + id);
  return it->second;
}

void CampaignService::step_locked(Campaign& c) {
  if (c.cancelled) return;
  // grid members that a crash between campaign_created and the last member_added left out
  if (c.members.size() < c.planned) {
    for (const campaign::Member& m : campaign::expand(c.spec)) add_member_locked(c, m, false);
  }
  bool all_done = true;
  std::map<std::string, JobStatus> status;
  for (const CampaignMember& m : c.members) {
    const std::optional<JobSnapshot> j = jobs_.get(m.job);
    if (!j) {
      all_done = false;
      continue;
    }
    status[m.job] = j->job.status;
    if (!member_done(j->job.status)) {
      all_done = false;
    } else if (!c.finished.count(m.job)) {
      append_locked(c, {{kMemberFinished, json{{"job", m.job}, {"status", to_string(j->job.status)}}.dump()}});
    }
  }
  // the bisection: one search per group, waiting while an angle of the group is unfinished
  if (c.spec.bisect) {
    const campaign::BisectSpec& b = *c.spec.bisect;
    for (const auto& group : campaign::bisect_groups(c.spec)) {
      std::vector<campaign::AngleOutcome> outcomes;
      for (const CampaignMember& m : c.members) {
        if (!m.rerun_of.empty()) continue;  // a re-run says nothing new of the flow's phase here
        bool in = true;
        for (const auto& [path, value] : group) in = in && m.axes.value(path, json(nullptr)) == value;
        if (!in) continue;
        const json theta = m.axes.value(b.axis, json(nullptr));
        if (!theta.is_number()) continue;
        campaign::AngleOutcome o{theta.get<double>(), std::nullopt};
        auto s = status.find(m.job);
        if (s != status.end() && member_done(s->second)) o.phase = campaign::phase_of_status(to_string(s->second));
        outcomes.push_back(o);
      }
      const campaign::BisectStep next = campaign::next_angle(outcomes, b);
      if (next.action == campaign::BisectStep::Action::run) {
        auto axes = group;
        axes.emplace_back(b.axis, next.theta);
        add_member_locked(c, campaign::make_member(c.spec, axes), true);
        all_done = false;
      } else if (next.action == campaign::BisectStep::Action::wait) {
        all_done = false;
      }
    }
  }
  if (all_done && !c.completed && !c.members.empty()) {
    const std::vector<analysis::CrossFit> f = analysis::cross_fits(analysis::records_from_table(table_locked(c)));
    json summary = json::object();
    for (const auto& x : f) {
      json k = json::object();
      for (const auto& co : x.coefficients) {
        k[co.name] = {std::isfinite(co.value) ? json(co.value) : json(nullptr),
                      std::isfinite(co.uncertainty) ? json(co.uncertainty) : json(nullptr)};
      }
      summary[x.name] = {{"ok", x.ok}, {"coefficients", k}};
    }
    json by_status = json::object();
    for (const auto& [job, s] : status) by_status[to_string(s)] = by_status.value(to_string(s), 0) + 1;
    append_locked(c, {{kFitPublished, json{{"fits", summary}}.dump()},
                      {kCompleted, json{{"members", c.members.size()}, {"by_status", by_status}}.dump()}});
  }
}

void CampaignService::poll() {
  std::lock_guard lock(mu_);
  for (auto& [id, c] : campaigns_) {
    if (!c.completed) step_locked(c);
  }
}

std::vector<CampaignService::Row> CampaignService::rows(const Campaign& c) const {
  std::vector<Row> out;
  for (const CampaignMember& m : c.members) {
    Row r{m, jobs_.get(m.job), nullptr, nullptr};
    if (r.job) {
      r.spec = json::parse(r.job->job.spec_json);
      auto cached = scalars_.find(m.job);
      if (cached != scalars_.end()) {
        r.scalars = cached->second;
      } else if (has_final_result(r.job->job.status)) {
        try {
          r.scalars = json::parse(jobs_.profiles(m.job).json).value("scalars", json(nullptr));
          scalars_[m.job] = r.scalars;
        } catch (const std::exception&) {
          // no readable result: the row shows no scalars
        }
      }
    }
    out.push_back(std::move(r));
  }
  return out;
}

json CampaignService::view_locked(const Campaign& c) const {
  json by_status = json::object();
  std::size_t done = 0, workers_busy = 0;
  double fraction = 0, wall = 0;
  int timed = 0;
  for (const CampaignMember& m : c.members) {
    const std::optional<JobSnapshot> j = jobs_.get(m.job);
    const std::string s = j ? to_string(j->job.status) : "missing";
    by_status[s].push_back(m.job);
    if (!j) continue;
    if (member_done(j->job.status)) {
      ++done;
      fraction += 1;
      const double w = epoch_s(j->job.finished_at) - epoch_s(j->job.started_at);
      if (std::isfinite(w) && w >= 0) {
        wall += w;
        ++timed;
      }
    } else {
      fraction += j->job.progress.fraction;
      workers_busy += j->job.status == JobStatus::running;
    }
  }
  const std::size_t n = c.members.size();
  json eta = nullptr;
  if (timed > 0 && n > 0) {
    const int workers = std::max(1, jobs_.options().workers);
    eta = (wall / timed) * (static_cast<double>(n) - fraction) / workers;
  }
  const std::string state = c.completed ? "completed" : c.cancelled ? "cancelled" : "running";
  return {{"id", c.id},
          {"name", c.spec.name},
          {"state", state},
          {"created_at", c.created_at},
          {"completed_at", c.completed_at.empty() ? json(nullptr) : json(c.completed_at)},
          {"members", n},
          {"grid_members", c.planned},
          {"adaptive_members", std::count_if(c.members.begin(), c.members.end(),
                                             [](const CampaignMember& m) { return m.adaptive; })},
          {"reruns", std::count_if(c.members.begin(), c.members.end(),
                                   [](const CampaignMember& m) { return !m.rerun_of.empty(); })},
          {"finished", done},
          {"running", workers_busy},
          {"progress", n ? fraction / static_cast<double>(n) : 0.0},
          {"eta_s", eta},
          {"eta_basis", timed ? "mean wall time of " + std::to_string(timed) + " finished members" : "none finished yet"},
          {"members_by_status", by_status},
          {"estimate", c.estimate},
          {"spec", c.spec_json}};
}

json CampaignService::list() const {
  std::lock_guard lock(mu_);
  json out = json::array();
  for (const auto& [id, c] : campaigns_) {
    json v = view_locked(c);
    v.erase("spec");
    v.erase("members_by_status");
    out.push_back(v);
  }
  return {{"campaigns", out}};
}

json CampaignService::view(const std::string& id) const {
  std::lock_guard lock(mu_);
  return view_locked(find_locked(id));
}

std::vector<Event> CampaignService::events(const std::string& id, std::int64_t after, std::size_t limit) const {
  {
    std::lock_guard lock(mu_);
    find_locked(id);
  }
  return store_.read_stream(stream_of(id), after, limit);
}

std::pair<std::int64_t, std::string> CampaignService::version_and_end(const std::string& id) const {
  std::lock_guard lock(mu_);
  const Campaign& c = find_locked(id);
  return {c.version, c.completed ? "completed" : c.cancelled ? "cancelled" : ""};
}

json CampaignService::table(const std::string& id) const {
  std::lock_guard lock(mu_);
  return table_locked(find_locked(id));
}

json CampaignService::table_locked(const Campaign& c) const {
  json out = json::array();
  std::vector<std::string> axes;
  for (const auto& a : c.spec.axes) axes.push_back(a.path);
  if (c.spec.bisect && std::find(axes.begin(), axes.end(), c.spec.bisect->axis) == axes.end()) {
    axes.push_back(c.spec.bisect->axis);
  }
  for (const Row& r : rows(c)) {
    json row = {{"job", r.member.job},
                {"adaptive", r.member.adaptive},
                {"W", campaign::value_at(r.spec, "geometry.W")},
                {"theta", campaign::value_at(r.spec, "protocol.theta")},
                {"seed", campaign::value_at(r.spec, "seed")},
                {"rerun_of", r.member.rerun_of.empty() ? json(nullptr) : json(r.member.rerun_of)},
                {"set", r.member.set}};
    json ax = json::object();
    for (const std::string& a : axes) ax[a] = campaign::value_at(r.spec, a);
    row["axes"] = ax;
    const std::string s = r.job ? to_string(r.job->job.status) : "missing";
    row["status"] = s;
    row["phase"] = member_done(r.job ? r.job->job.status : JobStatus::queued)
                       ? json(campaign::to_string(campaign::phase_of_status(s)))
                       : json(nullptr);
    json sc = json::object();
    if (r.scalars.is_object()) {
      for (const auto& [name, v] : r.scalars.items()) {
        if (!v.is_object()) continue;
        sc[name] = {{"value", v.value("value", json(nullptr))},
                    {"uncertainty", v.value("uncertainty", json(nullptr))},
                    {"unit", v.value("unit", json(""))}};
      }
    }
    row["scalars"] = sc;
    out.push_back(row);
  }
  const std::string state = c.completed ? "completed" : c.cancelled ? "cancelled" : "running";
  return {{"campaign", c.id}, {"name", c.spec.name}, {"state", state}, {"axes", axes}, {"rows", out}};
}

std::string CampaignService::table_csv(const std::string& id) const { return analysis::table_csv(table(id)); }

json CampaignService::fits(const std::string& id) const {
  std::lock_guard lock(mu_);
  const Campaign& c = find_locked(id);
  return analysis::fits_document(table_locked(c), c.completed);
}

std::string CampaignService::figure(const std::string& id, const std::string& name) const {
  json table, fits;
  {
    std::lock_guard lock(mu_);
    const Campaign& c = find_locked(id);
    table = table_locked(c);
    fits = analysis::fits_document(table, c.completed);
  }
  std::optional<std::string> svg = analysis::figure_svg(table, fits, name);
  if (!svg) {
    std::string names;
    for (const std::string& n : analysis::figure_names()) names += (names.empty() ? "" : ", ") + n;
    throw ServiceError(ErrorKind::not_found, "not_found", "no figure '" + name.substr(0, 40) + "' (" + names + ")");
  }
  return *svg;
}

json CampaignService::rerun(const std::string& id, const json& body) {
  if (!body.is_object()) throw SpecError("rerun", "must be a JSON object with where, members and set");
  for (const auto& [k, v] : body.items()) {
    if (k != "where" && k != "members" && k != "set" && k != "priority") {
      throw SpecError(k, "unknown field (a re-run has where, members, set, priority)");
    }
  }
  std::lock_guard lock(mu_);
  Campaign& c = campaigns_.at(find_locked(id).id);
  int priority = c.spec.priority;
  if (body.contains("priority")) {
    const json& p = body["priority"];
    if (!p.is_number_integer() || p.get<long long>() < -1000000 || p.get<long long>() > 1000000) {
      throw SpecError("priority", "must be an integer in [-1000000, 1000000] (higher runs first)");
    }
    priority = p.get<int>();
  }
  const json where = body.value("where", json::object());
  if (!where.is_object()) throw SpecError("where", "must be an object of dotted spec paths to values");
  const json picked = body.value("members", json::array());
  if (!picked.is_array() || !std::all_of(picked.begin(), picked.end(), [](const json& j) { return j.is_string(); })) {
    throw SpecError("members", "must be a list of job ids");
  }
  if (where.empty() && picked.empty()) throw SpecError("where", "say which members to re-run (where, or members)");
  const json set_doc = body.value("set", json{{"numerics.model", "explicit"}});
  if (!set_doc.is_object() || set_doc.empty()) throw SpecError("set", "must be a non-empty object of dotted spec paths to values");
  std::vector<std::pair<std::string, json>> set_pairs;
  for (const auto& [k, v] : set_doc.items()) set_pairs.emplace_back(k, v);

  if (c.cancelled) throw ServiceError(ErrorKind::conflict, "invalid_transition", "campaign " + id + " is cancelled");
  // the members chosen, then every re-run built and checked before anything is stored
  // copies: adding the re-runs below grows c.members, which would leave pointers dangling
  std::vector<CampaignMember> chosen;
  for (const CampaignMember& m : c.members) {
    if (!m.rerun_of.empty()) continue;
    const bool listed = std::find(picked.begin(), picked.end(), json(m.job)) != picked.end();
    bool matches = !where.empty();
    for (const auto& [path, value] : where.items()) {
      const json v = m.axes.value(path, json(nullptr));
      matches = matches && (v == value || (v.is_number() && value.is_number() && v.get<double>() == value.get<double>()));
    }
    if (listed || matches) chosen.push_back(m);
  }
  for (const json& j : picked) {
    if (std::none_of(c.members.begin(), c.members.end(), [&](const CampaignMember& m) { return m.job == j && m.rerun_of.empty(); })) {
      throw SpecError("members", "no member " + j.get<std::string>().substr(0, 40) + " in campaign " + id);
    }
  }
  if (chosen.empty()) throw SpecError("where", "selects no member of campaign " + id);
  std::vector<campaign::Member> reruns;
  for (const CampaignMember& m : chosen) {
    std::vector<std::pair<std::string, json>> axes;
    for (const auto& [path, value] : m.axes.items()) axes.emplace_back(path, value);
    campaign::Member r = campaign::make_rerun(c.spec, axes, set_pairs);
    if (JobService::id_of(r.spec) == m.job) {
      throw SpecError("set", "changes nothing: the re-run of " + m.job + " would be the member itself");
    }
    jobs_.check_submittable(r.spec);
    reruns.push_back(std::move(r));
  }
  json added = json::array();
  for (std::size_t k = 0; k < reruns.size(); ++k) {
    const SubmitOutcome out = jobs_.submit(reruns[k].spec, priority);
    const std::string job = out.job.job.id;
    added.push_back({{"job", job}, {"rerun_of", chosen[k].job}, {"created", out.created}});
    const bool known = std::any_of(c.members.begin(), c.members.end(), [&](const CampaignMember& x) { return x.job == job; });
    if (known) continue;
    append_locked(c, {{kMemberAdded, json{{"job", job}, {"axes", chosen[k].axes}, {"adaptive", false},
                                          {"created", out.created}, {"rerun_of", chosen[k].job}, {"set", set_doc}}
                                         .dump()}});
  }
  return {{"reruns", added}, {"estimate", estimate(reruns)}, {"campaign", view_locked(c)}};
}

json CampaignService::cancel(const std::string& id) {
  std::lock_guard lock(mu_);
  Campaign& c = campaigns_.at(find_locked(id).id);
  if (c.completed) throw ServiceError(ErrorKind::conflict, "invalid_transition", "campaign " + id + " is completed");
  int n = 0;
  for (const CampaignMember& m : c.members) {
    const std::optional<JobSnapshot> j = jobs_.get(m.job);
    if (!j || (j->job.status != JobStatus::queued && j->job.status != JobStatus::running)) continue;
    try {
      jobs_.cancel(m.job);
      ++n;
    } catch (const ServiceError&) {
      // it ended meanwhile
    }
  }
  if (!c.cancelled) append_locked(c, {{kCancelled, json{{"cancelled", n}}.dump()}});
  return view_locked(c);
}

json CampaignService::resume(const std::string& id) {
  std::lock_guard lock(mu_);
  Campaign& c = campaigns_.at(find_locked(id).id);
  int n = 0;
  for (const CampaignMember& m : c.members) {
    const std::optional<JobSnapshot> j = jobs_.get(m.job);
    if (!j || j->job.status != JobStatus::cancelled) continue;
    try {
      jobs_.resume(m.job);
      ++n;
    } catch (const ServiceError&) {
    }
  }
  if (c.cancelled || n > 0) append_locked(c, {{kResumed, json{{"resumed", n}}.dump()}});
  return view_locked(c);
}

// --- HTTP ---

namespace {

using httplib::Request;
using httplib::Response;

// a campaign's spec errors are invalid_campaign, every other refusal as for a job
template <class F>
httplib::Server::Handler handle(F f) {
  return guarded(std::move(f), "invalid_campaign");
}

std::string campaign_id(const Request& req) {
  const std::string id = req.matches[1];
  if (!valid_job_id(id)) throw ServiceError(ErrorKind::not_found, "not_found", "no campaign " + id.substr(0, 40));
  return id;
}

}  // namespace

void install_campaign_routes(httplib::Server& svr, CampaignService& cs) {
  const std::string id = "/v1/campaigns/([^/]+)";
  svr.Post("/v1/campaigns", handle([&cs](const Request& q, Response& r) {
             json doc;
             try {
               doc = json::parse(q.body);
             } catch (const json::parse_error& e) {
               throw ServiceError(ErrorKind::invalid, "malformed_json", std::string("the body is not JSON: ") + e.what());
             }
             const CampaignService::Submitted s = cs.submit(doc);
             r.set_header("Location", "/v1/campaigns/" + s.view["id"].get<std::string>());
             send(r, s.created ? 201 : 200, s.view.dump());
           }));
  svr.Get("/v1/campaigns", handle([&cs](const Request&, Response& r) { send(r, 200, cs.list().dump()); }));
  svr.Get(id, handle([&cs](const Request& q, Response& r) { send(r, 200, cs.view(campaign_id(q)).dump()); }));
  svr.Get(id + "/table", handle([&cs](const Request& q, Response& r) {
            const std::string format = q.has_param("format") ? q.get_param_value("format") : "json";
            if (format != "json" && format != "csv") {
              throw ServiceError(ErrorKind::invalid, "invalid_parameter",
                                 "must be 'json' or 'csv', got '" + format.substr(0, 40) + "'", "format");
            }
            if (format == "csv") {
              send(r, 200, cs.table_csv(campaign_id(q)), "text/csv");
            } else {
              send(r, 200, cs.table(campaign_id(q)).dump());
            }
          }));
  svr.Get(id + "/fits", handle([&cs](const Request& q, Response& r) { send(r, 200, cs.fits(campaign_id(q)).dump()); }));
  svr.Get(id + "/figures/([A-Za-z0-9_]+)\\.svg", handle([&cs](const Request& q, Response& r) {
            send(r, 200, cs.figure(campaign_id(q), q.matches[2]), "image/svg+xml");
          }));
  svr.Post(id + "/rerun", handle([&cs](const Request& q, Response& r) {
             json body;
             try {
               body = json::parse(q.body);
             } catch (const json::parse_error& e) {
               throw ServiceError(ErrorKind::invalid, "malformed_json", std::string("the body is not JSON: ") + e.what());
             }
             send(r, 201, cs.rerun(campaign_id(q), body).dump());
           }));
  svr.Post(id + "/cancel", handle([&cs](const Request& q, Response& r) { send(r, 202, cs.cancel(campaign_id(q)).dump()); }));
  svr.Post(id + "/resume", handle([&cs](const Request& q, Response& r) { send(r, 202, cs.resume(campaign_id(q)).dump()); }));
}

}  // namespace chute::server
