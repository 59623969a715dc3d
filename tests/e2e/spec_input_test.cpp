// The daemon's POST /v1/jobs with numbers a spec cannot hold: refused with 400, the field
// and the value as sent; nothing stored.
#include <gtest/gtest.h>

#include "e2e/daemon.hpp"

using namespace chute::e2e;
using nlohmann::json;

TEST(DaemonSpecInput, OutOfRangeNumbersAreRefusedNamingTheFieldAndTheValue) {
  TempDaemon d;
  auto c = d.client();
  struct Case { std::string body, field, sent; };
  const Case cases[] = {
      {R"({"material":{"kn":1e309}})", "material.kn", "1e309"},
      {R"({"numerics":{"threads":4294967297}})", "numerics.threads", "4294967297"},
      {R"({"checkpoint":{"keep":4294967299}})", "checkpoint.keep", "4294967299"},
      {R"({"sampling":{"every":4294967297}})", "sampling.every", "4294967297"},
      {R"({"priority":18446744073709551615})", "priority", "18446744073709551615"},
      {R"({"protocol":{"t_transient_max":15}})", "protocol.t_transient_max", "15"},
  };
  for (const Case& k : cases) {
    const json e = post_json(c, "/v1/jobs", k.body, 400)["error"];
    EXPECT_EQ(e["code"], "invalid_spec") << k.body;
    EXPECT_EQ(e["field"], k.field) << k.body;
    EXPECT_NE(e["message"].get<std::string>().find(k.sent), std::string::npos) << k.body << ": " << e.dump();
  }
  EXPECT_EQ(get_json(c, "/v1/jobs")["total"], 0) << "a refused submission is not stored";
}
