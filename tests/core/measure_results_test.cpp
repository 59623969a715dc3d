// The measurement JSON and its CSV export (measure/results.hpp).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <nlohmann/json.hpp>

#include "chute/measure/results.hpp"
#include "results_cmds.hpp"

namespace {

using namespace chute;
using namespace chute::measure;
using nlohmann::json;

Simulation lattice_sim() {
  Particles p;
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 5; ++i) {
        p.add(0.6 + 1.2 * i, -1.2 + 1.2 * j, 0.6 + 1.2 * k, 0.5, false);
        p.vx.back() = 0.1 * k;
      }
  EngineParams e;
  e.box = Box{true, 6.0, true, 1.8};
  e.gravity = {0, 0, 0};
  e.dt = 1e-3;
  return Simulation(std::move(p), e);
}

Spec small_spec() {
  Spec s;
  s.geometry.W = 3.6;
  s.geometry.Lx = 6.0;
  return s;
}

SamplerConfig small_config() {
  SamplerConfig c;
  c.W = 3.6;
  c.Lx = 6.0;
  c.dz = 0.4;
  c.dy = 1.2;
  c.blocks = 4;
  c.expected_samples = 8;
  return c;
}

// The lattice sampled over a whole sampling period of 8 samples.
ProfileSampler sampled_lattice() {
  Simulation sim = lattice_sim();
  ProfileSampler sampler(small_config());
  sampler.begin(sim);
  for (int s = 0; s < 8; ++s) sampler.sample(sim);
  sampler.finish();
  return sampler;
}

TEST(MeasureResults, WallCellsGiveTheSlidingVelocityAndTheRollingOfTheGrainsAgainstTheWalls) {
  // the grains of the outer columns roll on the walls: w_z = -v_x / R on the left wall,
  // +v_x / R on the right one (R = d/2), so the contact point is at rest
  Simulation sim = lattice_sim();
  EngineState st = sim.export_state();
  Particles& p = st.particles;
  for (std::size_t i = 0; i < p.n; ++i) {
    if (p.y[i] < -1.0) p.wz[i] = -p.vx[i] / 0.5;
    if (p.y[i] > 1.0) p.wz[i] = p.vx[i] / 0.5;
  }
  sim.restore(st);
  ProfileSampler sampler(small_config());
  sampler.begin(sim);
  for (int s = 0; s < 8; ++s) sampler.sample(sim);
  sampler.finish();
  const json j = json::parse(profiles_json(sampler, small_spec(), false));
  const json& pr = j.at("profiles");
  int checked = 0;
  for (std::size_t k = 0; k < pr.at("z").size(); ++k) {
    if (!pr.at("vx")[k].is_number() || !(pr.at("vx")[k].get<double>() > 0.01)) continue;
    EXPECT_NEAR(pr.at("vx_wall")[k].get<double>(), pr.at("vx")[k].get<double>(), 1e-12) << "slab " << k;
    EXPECT_NEAR(pr.at("wall_rolling")[k].get<double>(), 1.0, 1e-12) << "slab " << k;
    EXPECT_NEAR(pr.at("wz_wall_left")[k].get<double>(), -pr.at("wz_wall_right")[k].get<double>(), 1e-12);
    ++checked;
  }
  EXPECT_GT(checked, 4);
  EXPECT_TRUE(j.at("scalars").contains("v_s_wall_cells"));
  EXPECT_TRUE(j.at("scalars").contains("wall_rolling_creep"));
}

TEST(MeasureResults, RunWithoutSamplingPeriodGivesNullProfilesAndReasons) {
  ProfileSampler sampler(small_config());
  const json j = json::parse(profiles_json(sampler, small_spec(), false));
  EXPECT_TRUE(j["profiles"].is_null());
  EXPECT_TRUE(j["transverse"].is_null());
  EXPECT_TRUE(j["provisional"].get<bool>());
  EXPECT_EQ(j["samples"].get<int>(), 0);
  for (const auto& [name, s] : j["scalars"].items()) {
    EXPECT_TRUE(s["value"].is_null()) << name;
    EXPECT_NE(s["reason"].get<std::string>().find("sampling period"), std::string::npos) << name;
  }
  try {
    write_profiles_csv(j.dump(), "/tmp");
    FAIL() << "a document without profiles must be refused";
  } catch (const ResultsError& e) {
    EXPECT_EQ(e.kind(), ResultsError::Kind::document);
  }
}

TEST(MeasureResults, ProfilesStayProvisionalUntilTheSamplerFinishes) {
  Simulation sim = lattice_sim();
  ProfileSampler sampler(small_config());
  sampler.begin(sim);
  for (int s = 0; s < 3; ++s) sampler.sample(sim);
  json j = json::parse(profiles_json(sampler, small_spec(), false));
  EXPECT_TRUE(j["provisional"].get<bool>()) << "3 of 8 samples, not finished";
  EXPECT_EQ(j["samples"].get<int>(), 3);
  EXPECT_EQ(j["profiles"]["samples"].get<int>(), 3);
  sampler.finish();
  j = json::parse(profiles_json(sampler, small_spec(), false));
  EXPECT_FALSE(j["provisional"].get<bool>());
  j = json::parse(profiles_json(sampler, small_spec(), true));
  EXPECT_TRUE(j["provisional"].get<bool>()) << "the caller can still mark it provisional";
}

TEST(MeasureResults, CsvHasOneRowPerSlabAndPerCell) {
  ProfileSampler sampler = sampled_lattice();
  const std::string text = profiles_json(sampler, small_spec(), false);
  const json j = json::parse(text);
  const std::size_t nz = j["profiles"]["z"].size(), ny = j["transverse"]["y"].size();
  // the lattice's layers move at 0, 0.1, 0.2, 0.3: mean velocity within a layer's slabs
  EXPECT_NEAR(j["profiles"]["vx"][3].get<double>(), 0.1, 1e-12);

  const auto dir = std::filesystem::temp_directory_path() / ("chute-csv-" + std::to_string(::getpid()));
  const auto files = write_profiles_csv(text, dir.string());
  ASSERT_EQ(files.size(), 3u);
  auto lines = [](const std::string& path, std::string& header) {
    std::ifstream in(path);
    std::string line;
    std::size_t n = 0;
    while (std::getline(in, line)) {
      if (n == 0) header = line;
      ++n;
    }
    return n;
  };
  std::string header;
  EXPECT_EQ(lines((dir / "profiles.csv").string(), header), nz + 1);
  EXPECT_EQ(header.rfind("z,depth,", 0), 0u) << header;
  EXPECT_NE(header.find(",nu,"), std::string::npos) << header;
  EXPECT_EQ(lines((dir / "transverse.csv").string(), header), nz * ny + 1);
  EXPECT_EQ(header, "y,z,depth,nu,vx,T,wz,Txx,Tyy,Tzz");
  EXPECT_EQ(lines((dir / "scalars.csv").string(), header), j["scalars"].size() + 1);
  std::filesystem::remove_all(dir);
}

// A result written by an older chute lacks the fields added since (here the transverse
// temperature components): its CSV still has every row, with those cells empty.
TEST(MeasureResults, CsvOfAResultFromBeforeAFieldExistedHasEmptyCellsForIt) {
  ProfileSampler sampler = sampled_lattice();
  json j = json::parse(profiles_json(sampler, small_spec(), false));
  for (const char* f : {"Txx", "Tyy", "Tzz"}) j["transverse"].erase(f);
  j["transverse"]["T"] = 0.0;  // a field of another shape than expected is left empty too
  const std::size_t nz = j["profiles"]["z"].size(), ny = j["transverse"]["y"].size();
  const auto dir = std::filesystem::temp_directory_path() / ("chute-csv-old-" + std::to_string(::getpid()));
  const auto files = write_profiles_csv(j.dump(), dir.string());
  ASSERT_EQ(files.size(), 3u);
  std::ifstream in(dir / "transverse.csv");
  std::string line, last;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    last = line;
    ++n;
  }
  EXPECT_EQ(n, nz * ny + 1);
  std::vector<std::string> cells;
  std::stringstream row(last + ",");
  for (std::string c; std::getline(row, c, ',');) cells.push_back(c);
  ASSERT_EQ(cells.size(), 10u) << last;  // y,z,depth,nu,vx,T,wz,Txx,Tyy,Tzz
  EXPECT_FALSE(cells[3].empty()) << last;
  for (std::size_t c : {5u, 7u, 8u, 9u}) EXPECT_TRUE(cells[c].empty()) << "column " << c << ": " << last;
  std::filesystem::remove_all(dir);
}

// `chute profiles` and `chute plot`: files written, and the exit code of each failure
TEST(MeasureResults, ExportCommandsWriteFilesAndReportFailuresByExitCode) {
  ProfileSampler sampler = sampled_lattice();
  const auto dir = std::filesystem::temp_directory_path() / ("chute-cmds-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string result = (dir / "result.json").string();
  std::ofstream(result) << profiles_json(sampler, small_spec(), false);
  const std::string out = (dir / "out").string();
  EXPECT_EQ(cli::cmd_profiles({result, "--csv", out}), 0);
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / "profiles.csv"));
  EXPECT_EQ(cli::cmd_plot({result, "-o", out}), 0);
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / "profiles.svg"));
  EXPECT_EQ(cli::cmd_profiles({}), 2) << "usage";
  EXPECT_EQ(cli::cmd_plot({result, "-o"}), 2) << "usage";
  EXPECT_EQ(cli::cmd_profiles({(dir / "missing.json").string(), "--csv", out}), 4) << "unreadable input";
  const std::string empty = (dir / "empty.json").string();
  std::ofstream(empty) << profiles_json(ProfileSampler(small_config()), small_spec(), false);
  EXPECT_EQ(cli::cmd_plot({empty, "-o", out}), 12) << "a result without profiles";
  std::filesystem::remove_all(dir);
}

}  // namespace
