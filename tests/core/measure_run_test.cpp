// A short real chute run through chute::Run with a ProfileSampler: every field of the
// measurement JSON is finite, or null with a reason.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "chute/measure/profiles.hpp"
#include "chute/measure/results.hpp"
#include "chute/run/run.hpp"

namespace {

using nlohmann::json;

class MeasureShortRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    spec_ = new chute::Spec(chute::parse_spec(R"({
      "name": "measure-short", "seed": 3,
      "geometry": {"W": 4, "Lx": 6, "N": 200},
      "material": {"kn": 1e4},
      "protocol": {"theta_start": 60, "t_start": 2, "theta": 45, "t_transient_max": 4,
                   "t_sample": 4, "steady_window": 1, "steady_tol": 0.99},
      "numerics": {"dt_over_tc": 0.1, "threads": 1},
      "sampling": {"dz": 0.5, "dy": 1, "every": 10}})"));
    chute::Run run(*spec_);
    chute::measure::ProfileSampler sampler(chute::measure::sampler_config(*spec_));
    run.add_observer(&sampler);
    status_ = run.execute();
    samples_ = sampler.samples();
    text_ = new std::string(chute::measure::profiles_json(sampler, *spec_, false));
  }
  static void TearDownTestSuite() {
    delete spec_;
    delete text_;
  }
  static chute::Spec* spec_;
  static std::string* text_;
  static chute::Status status_;
  static std::int64_t samples_;
};
chute::Spec* MeasureShortRun::spec_ = nullptr;
std::string* MeasureShortRun::text_ = nullptr;
chute::Status MeasureShortRun::status_ = chute::Status::running;
std::int64_t MeasureShortRun::samples_ = 0;

TEST_F(MeasureShortRun, EveryProfileFieldIsFiniteWhereTheSlabHoldsGrains) {
  ASSERT_EQ(status_, chute::Status::steady);
  const json j = json::parse(*text_);
  EXPECT_FALSE(j["provisional"].get<bool>());
  EXPECT_GT(samples_, 10);
  EXPECT_EQ(j["samples"].get<std::int64_t>(), samples_);
  const json& pr = j["profiles"];
  ASSERT_TRUE(pr.is_object());
  const std::size_t nz = pr["z"].size();
  ASSERT_GT(nz, 10u);
  double integral = 0;
  for (std::size_t k = 0; k < nz; ++k) {
    ASSERT_TRUE(pr["nu"][k].is_number()) << "nu at slab " << k;
    const double nu = pr["nu"][k].get<double>();
    EXPECT_GE(nu, 0.0);
    EXPECT_LT(nu, 0.75);
    integral += nu * pr["dz"].get<double>();
    if (nu > 0) {
      for (const char* f : {"vx", "vy", "vz", "wx", "wy", "wz", "Txx", "Tyy", "Tzz", "T", "phi"}) {
        ASSERT_TRUE(pr[f][k].is_number()) << f << " at slab " << k;
        EXPECT_TRUE(std::isfinite(pr[f][k].get<double>())) << f << " at slab " << k;
      }
      EXPECT_GE(pr["T"][k].get<double>(), 0.0);
    }
  }
  // the grains' volume per unit area: N <V> / (W Lx), mobile and base grains
  EXPECT_GT(integral, 200 * 0.4 / (4 * 6));
  const json& tr = j["transverse"];
  ASSERT_EQ(tr["nu"].size(), nz);
  ASSERT_EQ(tr["nu"][0].size(), tr["y"].size());
  EXPECT_EQ(tr["y"].size(), 4u);
}

TEST_F(MeasureShortRun, EveryScalarHasAValueWithUnitOrAReason) {
  const json j = json::parse(*text_);
  const json& sc = j["scalars"];
  for (const char* name : {"Q_star", "Q_star_integral", "nu0", "l", "z0", "h", "V_max", "gammadot",
                           "depth_inflection", "v_inflection", "lambda", "v_s", "v_centre", "Delta_vx",
                           "kappa", "V_max_scaled", "l_over_W", "h_over_l", "Nc_creep",
                           "Txx_over_Tyy_flow", "wy_over_half_gammadot", "regime"}) {
    ASSERT_TRUE(sc.contains(name)) << name;
    const json& s = sc[name];
    if (s["value"].is_null()) {
      EXPECT_FALSE(s["reason"].get<std::string>().empty()) << name;
    } else if (s["value"].is_number()) {
      EXPECT_TRUE(std::isfinite(s["value"].get<double>())) << name;
      EXPECT_TRUE(s["unit"].is_string()) << name;
      if (s["uncertainty"].is_null()) {
        EXPECT_FALSE(s["uncertainty_reason"].get<std::string>().empty()) << name;
      }
    } else {
      EXPECT_TRUE(s["value"] == "I" || s["value"] == "II") << name;
    }
  }
  // the outflow is measured whatever the fits do
  ASSERT_TRUE(sc["Q_star"]["value"].is_number());
  ASSERT_TRUE(sc["Q_star_integral"]["value"].is_number());
  EXPECT_GT(sc["Q_star_integral"]["value"].get<double>(), 0.0);
}

TEST_F(MeasureShortRun, CsvAndSvgExportsAreWritten) {
  const auto dir = std::filesystem::temp_directory_path() / ("chute-measure-" + std::to_string(::getpid()));
  const auto csv = chute::measure::write_profiles_csv(*text_, dir.string());
  EXPECT_EQ(csv.size(), 3u);
  const auto svg = chute::measure::write_profile_plots(*text_, dir.string());
  EXPECT_GE(svg.size(), 1u);
  for (const auto& f : csv) EXPECT_GT(std::filesystem::file_size(f), 50u) << f;
  for (const auto& f : svg) EXPECT_GT(std::filesystem::file_size(f), 500u) << f;
  std::filesystem::remove_all(dir);
}

}  // namespace
