// A short real chute run through chute::Run with a ProfileSampler: every field of the
// measurement JSON is finite, or null with a reason.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "chute/measure/bed.hpp"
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
                   "t_sample": 4, "steady_window": 1, "steady_tol": 0.99, "bed_z0_tol": 100, "bed_nu_tol": 0.99},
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

// The bed watch on a tiny pile: the series holds z0 and the creeping zone's volume fraction
// at every point, within physical bounds, and over the sampling period they agree with the
// profile fit's z0 and nu0 (the estimator's definitions match the result's).
TEST(BedWatchRun, TheSeriesHoldsTheBedAndItAgreesWithTheSampledProfile) {
  const chute::Spec spec = chute::parse_spec(R"({
      "name": "bed-watch", "seed": 5,
      "geometry": {"W": 4, "Lx": 6, "N": 400},
      "material": {"kn": 1e4},
      "protocol": {"theta_start": 60, "t_start": 2, "theta": 35, "t_transient_max": 30,
                   "t_sample": 6, "steady_window": 2, "steady_tol": 0.5},
      "numerics": {"dt_over_tc": 0.1, "threads": 1},
      "sampling": {"every": 10}})");
  ASSERT_TRUE(spec.protocol.watch_bed);
  chute::Run run(spec);
  ASSERT_EQ(run.execute(), chute::Status::steady);
  const json r = run.result();
  const json& s = r["series"];
  ASSERT_TRUE(s.contains("z0") && s.contains("nu_creep"));
  const std::size_t n = s["t"].size();
  ASSERT_EQ(s["z0"].size(), n);
  ASSERT_EQ(s["nu_creep"].size(), n);
  const double t0 = r["steady_at"].get<double>();
  double z_sum = 0, nu_sum = 0;
  int z_n = 0, nu_n = 0;
  for (std::size_t k = 0; k < n; ++k) {
    ASSERT_TRUE(s["z0"][k].is_number()) << k;  // a pile always has a z0
    const double z0 = s["z0"][k].get<double>();
    EXPECT_GT(z0, chute::measure::BedProbe::kFloorMargin) << k;
    EXPECT_LT(z0, 60.0) << k;
    const bool sampling = s["t"][k].get<double>() >= t0;
    if (sampling) {
      z_sum += z0;
      ++z_n;
    }
    if (s["nu_creep"][k].is_number()) {
      const double nu = s["nu_creep"][k].get<double>();
      EXPECT_GT(nu, 0.2) << k;
      EXPECT_LT(nu, 0.74) << k;  // below the densest packing of spheres
      if (sampling) {
        nu_sum += nu;
        ++nu_n;
      }
    }
  }
  ASSERT_GT(z_n, 5);
  ASSERT_GT(nu_n, 5);  // the bed is deep enough for a creeping band
  const json& sc = r["scalars"];
  ASSERT_TRUE(sc["z0"]["value"].is_number());
  EXPECT_NEAR(z_sum / z_n, sc["z0"]["value"].get<double>(), 1.0);
  EXPECT_NEAR(nu_sum / nu_n, sc["nu0"]["value"].get<double>(), 0.04);
  // the age of the bed when sampling began, in the unit of time
  const json& age = r["bed_age"];
  EXPECT_EQ(age["unit"], "sqrt(d/g)");
  EXPECT_DOUBLE_EQ(age["since_start"].get<double>(), t0);
  if (age["since_drift"].is_number()) {
    EXPECT_GT(age["since_drift"].get<double>(), 0.0);
    EXPECT_LE(age["since_drift"].get<double>(), t0);
    EXPECT_NEAR(age["drift_at"].get<double>() + age["since_drift"].get<double>(), t0, 1e-9);
  } else {
    EXPECT_TRUE(age["reason"].is_string());
  }
}
