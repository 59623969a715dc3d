// The campaign service on an in-memory store and a job service that only queues: members
// a crash left out are submitted at the next start, limits and bad axes refuse the whole
// campaign before anything is stored, members queue below single jobs.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "chute/analysis/campaign.hpp"
#include "server/campaigns.hpp"
#include "server/memory_store.hpp"
#include "server/sha256.hpp"
#include "server/test_util.hpp"

using namespace chute::server;
using nlohmann::json;

namespace {

const char* kTiny = R"({"geometry": {"W": 3, "Lx": 6, "N": 150}, "material": {"kn": 1e4},
    "protocol": {"t_start": 1, "t_transient_max": 2, "t_sample": 1, "steady_window": 0.5}, "numerics": {"threads": 1, "max_steps": 1500}})";

json doc() { return {{"name", "unit"}, {"base", json::parse(kTiny)}, {"axes", {{"seed", {1, 2, 3}}}}}; }

class CampaignServiceTest : public ::testing::Test {
 protected:
  std::unique_ptr<JobService> jobs(Limits limits = {}) {
    ServiceOptions o;
    o.data_dir = dir_.path();
    o.workers = 0;  // queue only: members stay queued
    o.limits = limits;
    auto s = std::make_unique<JobService>(store_, o);
    s->start();
    return s;
  }
  std::size_t count(const std::string& type) {
    const auto log = store_.read_all();
    return static_cast<std::size_t>(std::count_if(log.begin(), log.end(), [&](const Event& e) { return e.type == type; }));
  }
  chute::test::TempDir dir_;
  MemoryEventStore store_;
};

}  // namespace

TEST_F(CampaignServiceTest, GridMembersACrashLeftOutAreSubmittedAtTheNextStart) {
  auto js = jobs();
  // what a crash after campaign_created and one member_added leaves in the store
  const chute::campaign::CampaignSpec spec = chute::campaign::parse_campaign(doc());
  const json canonical = chute::campaign::to_json(spec);
  const std::string id = sha256_hex(canonical.dump()).substr(0, 16);
  const std::vector<chute::campaign::Member> members = chute::campaign::expand(spec);
  store_.append(CampaignService::stream_of(id), 0,
                {{"campaign_created", json{{"spec", canonical}, {"members", 3}, {"estimate", nullptr}}.dump()}});
  const std::string first = js->submit(members[0].spec, -1).job.job.id;
  store_.append(CampaignService::stream_of(id), 1,
                {{"member_added", json{{"job", first}, {"axes", {{"seed", 1}}}, {"adaptive", false}}.dump()}});

  CampaignService cs(store_, *js, 60.0);  // the watcher's first pass runs at start
  cs.start();
  cs.poll();
  const json v = cs.view(id);
  EXPECT_EQ(v["members"], 3);
  EXPECT_EQ(v["members_by_status"]["queued"].size(), 3u);
  EXPECT_EQ(count("member_added"), 3u);
  EXPECT_EQ(count("submitted"), 3u);
  // submitting the same document again creates nothing
  const std::size_t before = store_.read_all().size();
  const CampaignService::Submitted again = cs.submit(doc());
  EXPECT_FALSE(again.created);
  EXPECT_EQ(again.view["id"], id);
  EXPECT_EQ(store_.read_all().size(), before);
  cs.shutdown();
}

TEST_F(CampaignServiceTest, MembersQueueBelowSingleJobs) {
  auto js = jobs();
  CampaignService cs(store_, *js, 60.0);
  cs.start();
  const CampaignService::Submitted s = cs.submit(doc());
  ASSERT_TRUE(s.created);
  for (const json& id : s.view["members_by_status"]["queued"]) EXPECT_EQ(js->get(id)->job.priority, -1);
  json d = doc();
  d["priority"] = 5;
  d["name"] = "urgent";
  EXPECT_EQ(chute::campaign::parse_campaign(d).priority, 5);
}

TEST_F(CampaignServiceTest, LimitsAndBadAxesRefuseTheWholeCampaignBeforeAnythingIsStored) {
  Limits limits;
  limits.max_grains = 100;  // the members have 150
  auto js = jobs(limits);
  CampaignService cs(store_, *js, 60.0);
  cs.start();
  try {
    cs.submit(doc());
    FAIL() << "accepted";
  } catch (const ServiceError& e) {
    EXPECT_EQ(e.field(), "geometry.N");
  }
  json bad = doc();
  bad["axes"]["geometry.W"] = {3, -2};
  try {
    cs.submit(bad);
    FAIL() << "accepted";
  } catch (const chute::SpecError& e) {
    EXPECT_EQ(e.field(), "axes.geometry.W");
  }
  EXPECT_TRUE(store_.read_all().empty());
  EXPECT_EQ(cs.list()["campaigns"].size(), 0u);
}

TEST_F(CampaignServiceTest, CostEstimateIsGrainsTimesStepsOverTheRateAndStoredAtCreation) {
  auto js = jobs();
  CampaignService cs(store_, *js, 60.0);
  cs.start();
  const json e = cs.submit(doc()).view["estimate"];
  // no job has run here: the benchmark's dense-bed rate; 150 grains, max_steps 1500
  const double rate = e["particle_steps_per_s_per_thread"];
  EXPECT_DOUBLE_EQ(rate, 1.8e7);
  ASSERT_EQ(e["cpu_s_per_member"].size(), 3u);
  for (const json& s : e["cpu_s_per_member"]) EXPECT_DOUBLE_EQ(s.get<double>(), 150.0 * 1500 / rate);
  EXPECT_DOUBLE_EQ(e["cpu_s_total"].get<double>(), 3 * 150.0 * 1500 / rate);
  EXPECT_LE(e["auto"].get<double>(), e["cpu_s_total"].get<double>());
  // the estimate is in the campaign_created event
  const auto log = store_.read_all();
  ASSERT_FALSE(log.empty());
  EXPECT_EQ(log[0].type, "campaign_created");
  EXPECT_EQ(json::parse(log[0].data)["estimate"], e);
}
