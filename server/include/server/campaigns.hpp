#pragma once
// Campaigns in the daemon: a campaign's members are ordinary jobs, submitted through the job
// service (so a member shared by two campaigns, or a campaign submitted twice, creates
// nothing new), and its own events live in the same store, in the stream "campaign-<id>":
//
//   campaign_created   spec (canonical campaign document), members (grid size), estimate
//   member_added       job, axes (path -> value), adaptive (bool: added by the bisection), created,
//                      and for a re-run: rerun_of (job), set (path -> value)
//   member_finished    job, status
//   fit_published      fits (name -> {ok, coefficients: name -> [value, uncertainty]})
//   campaign_completed members, by_status
//   campaign_cancelled cancelled (jobs)        campaign_resumed resumed (jobs)
//
// A watcher thread follows the members: it records their ends, adds the bisection's next
// angles, submits grid members a crash left out, and publishes the fits once every member
// has ended. docs/campaigns.md has the routes and documents.
#include <atomic>
#include <condition_variable>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "chute/analysis/campaign.hpp"
#include "chute/analysis/cross_fits.hpp"
#include "server/event_store.hpp"
#include "server/job_service.hpp"

namespace httplib {
class Server;
}

namespace chute::server {

struct CampaignMember {
  std::string job;
  nlohmann::json axes = nlohmann::json::object();  ///< path -> value
  bool adaptive = false;
  std::string rerun_of;                              ///< the member this re-runs at other numerics, or empty
  nlohmann::json set = nlohmann::json::object();     ///< of a re-run: path -> value set on the member's spec
};

/// A campaign as folded from its stream.
struct Campaign {
  std::string id;                  ///< 16 hex digits; the stream is "campaign-" + id
  std::int64_t version = 0;
  campaign::CampaignSpec spec;
  nlohmann::json spec_json;        ///< canonical
  nlohmann::json estimate;         ///< the cost estimate stored at creation
  std::size_t planned = 0;         ///< grid members
  std::vector<CampaignMember> members;
  std::map<std::string, std::string> finished;  ///< job -> status, as recorded
  bool cancelled = false;
  bool completed = false;
  std::string created_at, completed_at;
};

class CampaignService {
 public:
  CampaignService(EventStore& store, JobService& jobs, double poll_s = 0.2);
  ~CampaignService();
  CampaignService(const CampaignService&) = delete;
  CampaignService& operator=(const CampaignService&) = delete;

  /// Replays the campaign streams, then starts the watcher. Call after the job service's start().
  void start();
  void shutdown();

  struct Submitted {
    nlohmann::json view;
    bool created = false;
  };
  /// Validates the document (SpecError naming the field) and every member against the job
  /// limits before anything is stored, then creates the campaign and its members.
  Submitted submit(const nlohmann::json& doc);
  nlohmann::json list() const;
  /// Members by status, progress, ETA and the cost estimate. Throws ServiceError not_found.
  nlohmann::json view(const std::string& id) const;
  nlohmann::json table(const std::string& id) const;
  std::string table_csv(const std::string& id) const;
  nlohmann::json fits(const std::string& id) const;
  /// names: analysis::figure_names(); ServiceError not_found for another
  std::string figure(const std::string& id, const std::string& name) const;
  /// The campaign's stored events after version `after`. Throws ServiceError not_found.
  std::vector<Event> events(const std::string& id, std::int64_t after, std::size_t limit) const;
  /// The stream's version, and the state once completed or cancelled (empty while running).
  std::pair<std::int64_t, std::string> version_and_end(const std::string& id) const;
  /// Re-runs chosen members at other numerics (docs/campaigns.md, "Re-runs"):
  /// {"where": {path: value}, "members": [job], "set": {path: value}}, "set" defaulting to
  /// {"numerics.model": "explicit"} (the paper's numerics for an auto campaign). Each re-run
  /// is a job of its own, kept out of the cross-run fits and compared with its member.
  /// SpecError naming the field; ServiceError not_found. Returns the re-runs and the view.
  nlohmann::json rerun(const std::string& id, const nlohmann::json& body);
  nlohmann::json cancel(const std::string& id);
  nlohmann::json resume(const std::string& id);
  /// One pass of the watcher (the thread calls it every poll_s).
  void poll();

  static std::string stream_of(const std::string& id) { return "campaign-" + id; }

 private:
  struct Row;
  void append_locked(Campaign& c, const std::vector<NewEvent>& events);
  void add_member_locked(Campaign& c, const campaign::Member& m, bool adaptive);
  void step_locked(Campaign& c);
  const Campaign& find_locked(const std::string& id) const;
  std::vector<Row> rows(const Campaign& c) const;
  nlohmann::json table_locked(const Campaign& c) const;
  nlohmann::json view_locked(const Campaign& c) const;
  nlohmann::json estimate(const std::vector<campaign::Member>& members) const;

  EventStore& store_;
  JobService& jobs_;
  double poll_s_;
  mutable std::mutex mu_;
  std::map<std::string, Campaign> campaigns_;
  mutable std::map<std::string, nlohmann::json> scalars_;  // job -> result scalars, once final
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread watcher_;
};

/// The /v1/campaigns routes (docs/campaigns.md).
void install_campaign_routes(httplib::Server& svr, CampaignService& campaigns);

}  // namespace chute::server
