// The real chute client against the real daemon: output and exit codes a script relies on.
#include <gtest/gtest.h>

#include <fstream>

#include "core/scenes.hpp"
#include "e2e/daemon.hpp"

using namespace chute::e2e;
using nlohmann::json;

namespace {

class ClientTest : public ::testing::Test {
 protected:
  void SetUp() override {
    spec_ = (daemon_.folder() / "tiny.json").string();
    std::ofstream(spec_) << chute::e2e::tiny_spec(1);
  }
  chute::e2e::Finished chute(std::vector<std::string> args) {
    args.push_back("--server");
    args.push_back(daemon_.url());
    return run_program(CHUTE_BIN, args);
  }
  std::string file(const std::string& name, const std::string& text) {
    const auto p = (daemon_.folder() / name).string();
    std::ofstream(p) << text;
    return p;
  }

  chute::e2e::TempDaemon daemon_;
  std::string spec_;
};

std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }

}  // namespace

TEST_F(ClientTest, SubmitWaitPrintsTheIdAndTheProfileSummary) {
  const auto f = chute({"submit", spec_, "--wait"});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const std::string id = first_line(f.out);
  EXPECT_EQ(id.size(), 16u);
  EXPECT_NE(f.out.find("status capped"), std::string::npos) << f.out;
  EXPECT_NE(f.err.find("submitted job " + id), std::string::npos) << f.err;

  const auto again = chute({"submit", spec_});
  EXPECT_EQ(again.exit_code, 0);
  EXPECT_EQ(first_line(again.out), id);
  EXPECT_NE(again.err.find("same spec and seed"), std::string::npos);
}

// The summary of a finished job prints the warnings of its result: here a flow declared
// steady by a loose test while it still slows down.
TEST_F(ClientTest, SubmitWaitPrintsTheResultsWarnings) {
  const std::string drifting = file("drifting.json", chute::testing::kDriftingSpec);
  const auto f = chute({"submit", drifting, "--wait"});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  EXPECT_NE(f.out.find("status steady"), std::string::npos) << f.out;
  EXPECT_NE(f.out.find("  warning: the flow drifted during sampling"), std::string::npos) << f.out;
}

TEST_F(ClientTest, ListStatusProfilesAndWatchReportAFinishedJob) {
  const std::string id = first_line(chute({"submit", spec_, "--wait", "--quiet"}).out);
  const auto list = chute({"list"});
  EXPECT_EQ(list.exit_code, 0);
  EXPECT_NE(list.out.find(id), std::string::npos) << list.out;
  EXPECT_NE(list.out.find("capped"), std::string::npos);

  const auto status = chute({"status", id, "--json"});
  EXPECT_EQ(status.exit_code, 0);
  EXPECT_EQ(json::parse(status.out)["status"], "capped");

  const std::string out = (daemon_.folder() / "result.json").string();
  EXPECT_EQ(chute({"profiles", id, "-o", out}).exit_code, 0);
  std::ifstream in(out);
  EXPECT_EQ(json::parse(in)["job"], id);

  const auto watch = chute({"watch", id});
  EXPECT_EQ(watch.exit_code, 0);
  EXPECT_NE(watch.err.find("capped"), std::string::npos) << watch.err;
}

TEST_F(ClientTest, CancelAndResumeAndTheirExitCodes) {
  const std::string endless = file("endless.json", chute::e2e::endless_spec(3));
  const std::string id = first_line(chute({"submit", endless}).out);
  const auto cancel = chute({"cancel", id});
  EXPECT_EQ(cancel.exit_code, 0) << cancel.err;
  auto c = daemon_.client();
  chute::e2e::wait_final(c, id, 20);
  EXPECT_EQ(chute({"watch", id}).exit_code, 9);
  EXPECT_EQ(chute({"cancel", id}).exit_code, 7);
  EXPECT_EQ(chute({"resume", id}).exit_code, 0);
  EXPECT_EQ(chute({"resume", id}).exit_code, 7);
  EXPECT_EQ(chute({"cancel", id}).exit_code, 0);
}

TEST_F(ClientTest, FailuresHaveTheirDocumentedExitCodes) {
  EXPECT_EQ(chute({"status", "0123456789abcdef"}).exit_code, 6);
  const auto bad = chute({"submit", file("bad.json", R"({"material":{"kn":-1}})")});
  EXPECT_EQ(bad.exit_code, 3);
  EXPECT_NE(bad.err.find("material.kn"), std::string::npos) << bad.err;
  EXPECT_EQ(chute({"submit", (daemon_.folder() / "missing.json").string()}).exit_code, 4);
  EXPECT_EQ(chute({"submit"}).exit_code, 2);
  EXPECT_EQ(chute({"list", "--bogus"}).exit_code, 2);
  const auto gone = run_program(CHUTE_BIN, {"list", "--server", "http://127.0.0.1:1"});
  EXPECT_EQ(gone.exit_code, 5);
  EXPECT_NE(gone.err.find("cannot reach"), std::string::npos);
}
